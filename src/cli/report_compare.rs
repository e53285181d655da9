//! `ribbon report --compare A B`: where each side comes from, and what is
//! printed. The comparison itself is `report::compare`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::report::ReportArgs;
use super::InputError;
use crate::report::compare::{write_comparison, Comparison, Side};
use crate::report::load::{load_samples_from, LoadError};
use crate::report::{BootstrapOptions, ReportOptions, SampleRecord};
use crate::store::StoreError;

/// Where one side of `--compare` comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct SideSource {
    /// The database.
    pub db: PathBuf,
    /// One campaign of it, or every finished sample.
    pub campaign: Option<String>,
}

impl SideSource {
    /// `NAME` (a campaign of `default_db`), `PATH` (a database: all its
    /// samples) or `PATH:NAME` (a campaign of that database). A word that
    /// names an existing file is a database.
    pub fn parse(text: &str, default_db: &Path) -> SideSource {
        if Path::new(text).is_file() {
            return SideSource {
                db: text.into(),
                campaign: None,
            };
        }
        if let Some((path, name)) = text.rsplit_once(':') {
            if Path::new(path).is_file() && !name.is_empty() {
                return SideSource {
                    db: path.into(),
                    campaign: Some(name.to_string()),
                };
            }
        }
        SideSource {
            db: default_db.to_path_buf(),
            campaign: Some(text.to_string()),
        }
    }

    /// The label of the side in the tables: the campaign, else the file stem.
    pub fn label(&self) -> String {
        self.campaign.clone().unwrap_or_else(|| {
            self.db.file_stem().map_or_else(
                || self.db.display().to_string(),
                |s| s.to_string_lossy().into(),
            )
        })
    }

    fn load(&self) -> anyhow::Result<Vec<SampleRecord>> {
        load_samples_from(&self.db, self.campaign.as_deref()).map_err(|e| match e {
            LoadError::Store(StoreError::Missing(_)) => anyhow::Error::new(InputError(format!(
                "--compare: no database at {} (a side is CAMPAIGN in --db, a database PATH, or \
                 PATH:CAMPAIGN)",
                self.db.display()
            ))),
            LoadError::UnknownCampaign(_) => anyhow::Error::new(InputError(format!(
                "--compare: {e} (a side is CAMPAIGN in --db, a database PATH, or PATH:CAMPAIGN)"
            ))),
            LoadError::Store(e) => e.into(),
        })
    }
}

/// What `ribbon report --compare A B --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct CompareOutput {
    pub out_dir: PathBuf,
    pub comparison: Comparison,
}

/// Run `ribbon report --compare A B`.
pub fn run(args: &ReportArgs, sides: &[String]) -> anyhow::Result<()> {
    let [a, b] = sides else {
        anyhow::bail!(InputError("--compare takes two sides, A and B".into()));
    };
    let (a, b) = (
        SideSource::parse(a, &args.db.db),
        SideSource::parse(b, &args.db.db),
    );
    let (samples_a, samples_b) = (a.load()?, b.load()?);
    let opts = ReportOptions {
        bootstrap: BootstrapOptions {
            resamples: args.resamples,
            seed: args.seed,
        },
        title: format!("ribbon report: {} against {}", b.label(), a.label()),
        lower_bounds: args.lower_bounds.clone(),
        lag_tolerance: args.lag_tolerance,
        ..Default::default()
    };
    let comparison = write_comparison(
        &Side {
            label: a.label(),
            samples: &samples_a,
        },
        &Side {
            label: b.label(),
            samples: &samples_b,
        },
        &args.out,
        &opts,
    )?;
    if args.json {
        let out = CompareOutput {
            out_dir: args.out.clone(),
            comparison,
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let md = std::fs::read_to_string(args.out.join("compare.md"))?;
        print!("{md}");
        println!(
            "\nwritten to {}: compare.md, compare.json, compare_vs_continuum.png/.svg, and each \
             side's full report in {}/",
            args.out.display(),
            comparison
                .reports
                .iter()
                .filter_map(|r| r.fits_json.parent())
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join("/ and ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_side_is_a_campaign_a_database_or_both() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.sqlite");
        std::fs::write(&db, b"").unwrap();
        let default = Path::new("ribbon.sqlite");
        let word = db.display().to_string();
        assert_eq!(
            SideSource::parse("paper", default),
            SideSource {
                db: default.into(),
                campaign: Some("paper".into())
            }
        );
        assert_eq!(SideSource::parse(&word, default).campaign, None);
        assert_eq!(SideSource::parse(&word, default).label(), "x");
        let both = SideSource::parse(&format!("{word}:paper"), default);
        assert_eq!((both.db, both.campaign), (db, Some("paper".into())));
    }
}
