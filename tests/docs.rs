//! The documentation cannot drift from the code: the README's Commands table
//! against `--help` of every subcommand, every link of the documentation
//! resolving inside the repository, and every example of SCHEMA.md run as
//! written on a small real campaign.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{ribbon, run, write_sweep};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(repo().join(rel)).unwrap()
}

fn help(args: &[&str]) -> String {
    let out = ribbon().args(args).arg("--help").output().unwrap();
    assert!(out.status.success(), "ribbon {args:?} --help");
    String::from_utf8(out.stdout).unwrap()
}

/// The subcommands a help text lists under `Commands:` (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// The long flags a help text lists under `Options:` (without --help, --version).
fn help_flags(help: &str) -> BTreeSet<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Options:"))
        .filter_map(|l| {
            let t = l.trim_start();
            let t = t
                .strip_prefix('-')
                .filter(|r| !r.starts_with('-'))
                .map_or(t, |r| r.split_once(", ").map_or(t, |(_, rest)| rest));
            t.strip_prefix("--").map(|r| {
                format!(
                    "--{}",
                    r.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                        .next()
                        .unwrap()
                )
            })
        })
        .filter(|f| f != "--help" && f != "--version")
        .collect()
}

/// Every `--flag` written in a piece of documentation.
fn doc_flags(text: &str) -> BTreeSet<String> {
    let b = text.as_bytes();
    let mut out = BTreeSet::new();
    let mut i = 0;
    while i + 2 < b.len() {
        let starts = b[i] == b'-'
            && b[i + 1] == b'-'
            && b[i + 2].is_ascii_lowercase()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-'));
        if starts {
            let mut j = i + 2;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b[j] == b'-') {
                j += 1;
            }
            out.insert(text[i..j].trim_end_matches('-').to_string());
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// The text of the markdown section under `heading` (to the next heading of
/// the same or a higher level).
fn section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md
        .find(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("no section {heading}"))
        + 1;
    let level = heading.chars().take_while(|c| *c == '#').count();
    let rest = &md[start + heading.len()..];
    let end = rest
        .lines()
        .scan(0usize, |pos, l| {
            let at = *pos;
            *pos += l.len() + 1;
            Some((at, l))
        })
        .find(|(_, l)| {
            let n = l.chars().take_while(|c| *c == '#').count();
            n > 0 && n <= level && l.chars().nth(n) == Some(' ')
        })
        .map_or(rest.len(), |(at, _)| at);
    &md[start..start + heading.len() + end]
}

/// Sections beyond the table that document a command's flags.
const FLAG_SECTIONS: &[(&str, &str)] = &[
    ("simulate", "### `simulate` flags"),
    ("bench", "### `simulate` flags"),
    ("slurm", "## Running on a cluster"),
];

#[test]
fn the_commands_table_lists_every_subcommand_and_flag_of_help() {
    let readme = read("README.md");
    let table = section(&readme, "## Commands");
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| `ribbon "))
        .collect();
    let row_command = |row: &str| {
        row["| `ribbon ".len()..]
            .split([' ', '`'])
            .next()
            .unwrap()
            .to_string()
    };
    let commands = subcommands(&help(&[]));
    let documented: Vec<String> = rows.iter().map(|r| row_command(r)).collect();
    assert_eq!(
        documented, commands,
        "README's Commands table against `ribbon --help`"
    );

    let mut problems = Vec::new();
    for (row, cmd) in rows.iter().zip(&commands) {
        let top = help(&[cmd]);
        let leaves = subcommands(&top);
        let mut flags = help_flags(&top);
        for leaf in &leaves {
            if !row.contains(leaf.as_str()) {
                problems.push(format!("`ribbon {cmd}`: the row does not name `{leaf}`"));
            }
            flags.extend(help_flags(&help(&[cmd, leaf])));
        }
        let mut docs = row.to_string();
        for (c, heading) in FLAG_SECTIONS {
            if c == cmd {
                docs.push_str(section(&readme, heading));
            }
        }
        let written = doc_flags(&docs);
        for f in flags.difference(&written) {
            problems.push(format!(
                "`ribbon {cmd}`: `{f}` is in --help but not in the README"
            ));
        }
        for f in doc_flags(row).difference(&flags) {
            problems.push(format!(
                "`ribbon {cmd}`: the README's `{f}` is not in --help"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn help_parsing_finds_flags_and_subcommands() {
    let h = "Usage: x\n\nCommands:\n  list  L\n  help  H\n\nOptions:\n      --db <PATH>  D\n  -j, --json  J\n      --watch [<S>]  W\n  -h, --help  H\n";
    assert_eq!(subcommands(h), vec!["list"]);
    assert_eq!(
        help_flags(h).into_iter().collect::<Vec<_>>(),
        vec!["--db", "--json", "--watch"]
    );
    assert_eq!(
        doc_flags("`x [--db PATH] [--format table\\|csv]` a--b --x- `--to FILE`")
            .into_iter()
            .collect::<Vec<_>>(),
        vec!["--db", "--format", "--to", "--x"]
    );
}

/// Markdown link targets `[text](target)` of a file.
fn links(md: &str) -> Vec<String> {
    md.split("](")
        .skip(1)
        .filter_map(|s| s.split_once(')').map(|(t, _)| t.to_string()))
        .collect()
}

#[test]
fn every_link_of_the_documentation_resolves_inside_the_repository() {
    let root = repo().canonicalize().unwrap();
    let mut files = vec![
        "README.md".to_string(),
        "SWEEPS.md".to_string(),
        "SCHEMA.md".to_string(),
    ];
    // docs/*.md and the README of each folder of docs/ (docs/results/,
    // docs/onset-methods/).
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().into_string().unwrap();
        if name.ends_with(".md") {
            files.push(format!("docs/{name}"));
        } else if e.path().join("README.md").is_file() {
            files.push(format!("docs/{name}/README.md"));
        }
    }
    assert!(files.contains(&"docs/model.md".to_string()));
    assert!(files.contains(&"docs/onset-methods/README.md".to_string()));
    let mut problems = Vec::new();
    for f in &files {
        let text = read(f);
        if text.contains("../shared") || text.contains("PHYSICS.md") || text.contains("DESIGN.md") {
            problems.push(format!(
                "{f}: points outside the repository (../shared, PHYSICS.md, DESIGN.md)"
            ));
        }
        let dir = root.join(f).parent().unwrap().to_path_buf();
        for target in links(&text) {
            if target.starts_with("http://")
                || target.starts_with("https://")
                || target.starts_with('#')
            {
                continue;
            }
            let path = target.split('#').next().unwrap();
            match dir.join(path).canonicalize() {
                Ok(p) if p.starts_with(&root) => {}
                Ok(p) => problems.push(format!(
                    "{f}: `{target}` is outside the repository ({})",
                    p.display()
                )),
                Err(_) => problems.push(format!("{f}: `{target}` does not exist")),
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A demo-like campaign `demo`: longitudinal and other phases, stress points
/// at alpha = 50 past buckling, and one job that fails (Newton stalls on this
/// coarse mesh).
const DEMO_LIKE: &str = r#"campaign = "demo"
description = "tests/docs.rs: SCHEMA.md's examples on a small real campaign"
[fixed]
nodes = 800
alpha_max = 60
alpha_step = 4
stress_alphas = [30, 50]
[grid]
h_over_w = 0.02
width = 0.0254
tension = { values = [0.004, 0.005, 0.006, 0.012] }
"#;

/// The fenced code blocks of `md` in language `lang`.
fn blocks(md: &str, lang: &str) -> Vec<String> {
    let fence = format!("```{lang}\n");
    md.split(&fence)
        .skip(1)
        .map(|b| b.split("\n```").next().unwrap().to_string() + "\n")
        .collect()
}

#[test]
fn every_example_of_schema_md_runs_verbatim_on_a_demo_like_database() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = write_sweep(d, "demo.toml", DEMO_LIKE);
    let out = run(&["run", sweep.to_str().unwrap(), "--workers", "2"], d);
    assert!(out.code == 0 || out.code == 1, "{}", out.stderr);
    let db = d.join("ribbon.sqlite");
    let bin = Path::new(env!("CARGO_BIN_EXE_ribbon")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );

    let schema = read("SCHEMA.md");
    let sh = blocks(&schema, "sh");
    let py = blocks(&schema, "python");
    assert!(
        sh.len() >= 5 && py.len() >= 2,
        "{} sh, {} python",
        sh.len(),
        py.len()
    );
    for block in &sh {
        let out = Command::new("bash")
            .args(["-euo", "pipefail", "-c", block])
            .current_dir(d)
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{block}\nstdout: {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The CSV example found the campaign: a header and at least one row.
    let csv = std::fs::read_to_string(d.join("onset.csv")).unwrap();
    assert!(csv.lines().count() >= 2, "onset.csv: {csv}");

    // Python: from another directory, the database path as the argument.
    let elsewhere = tempfile::tempdir().unwrap();
    for block in &py {
        let out = Command::new("python3")
            .args(["-c", block, db.to_str().unwrap()])
            .current_dir(elsewhere.path())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && !stdout.trim().is_empty(),
            "{block}\nstdout: {stdout}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
