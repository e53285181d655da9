//! `nodes = "auto"` meets its target: a sample run on the mesh `auto`
//! chooses for a 2 % target lies within 2 % of the converged value of the
//! accuracy study (`sweeps/accuracy.toml`, structured CST to 45 552 nodes,
//! onset only: the Richardson limit of the three finest, computed at commit
//! e5dd021 and stored here), on `alpha_c` and on the onset wavelength.

use ribbon::experiment::resolution::auto_nodes;
use ribbon::experiment::{run_sample, Observe, SampleParams};
use ribbon::mechanics::{BendModel, StretchModel};
use ribbon::mesh::MeshKind;

/// Target relative error.
const TARGET: f64 = 0.02;

/// The accuracy study's converged `(alpha_c, lambda/L)` of one series.
struct Converged {
    h_over_w: f64,
    tension: f64,
    bend: BendModel,
    alpha_c: f64,
    lambda_over_l: f64,
}

/// Two series: the shell on the 1/eps = 20 ribbon, the hinge on the
/// 1/eps = 80 one (each the one whose `lambda` law is the tighter).
const SERIES: [Converged; 2] = [
    Converged {
        h_over_w: 0.01,
        tension: 0.002,
        bend: BendModel::Shell,
        alpha_c: 50.970,
        lambda_over_l: 0.04664,
    },
    Converged {
        h_over_w: 0.005,
        tension: 0.002,
        bend: BendModel::Hinge,
        alpha_c: 36.011,
        lambda_over_l: 0.03030,
    },
];

#[test]
fn auto_meets_its_target_against_the_converged_accuracy_study() {
    for c in SERIES {
        let base = SampleParams {
            h_over_w: c.h_over_w,
            tension: c.tension,
            bend: c.bend,
            mesh: MeshKind::Structured,
            stretch: StretchModel::Cst,
            alpha_max: 80.0,
            stress_alphas: vec![],
            observe: Observe::Onset,
            ..Default::default()
        };
        let auto = auto_nodes(&base, TARGET).unwrap();
        let p = SampleParams {
            nodes: auto.nodes,
            ..base
        };
        let res = run_sample(&p, |_| {}).unwrap();
        let alpha_error = res.alpha_c.unwrap() / c.alpha_c - 1.0;
        let lambda_error = res.lambda_over_l_onset.unwrap() / c.lambda_over_l - 1.0;
        let what = format!(
            "{} h/W {} on {} nodes: alpha_c {alpha_error:+.4}, lambda {lambda_error:+.4}",
            c.bend, c.h_over_w, auto.nodes
        );
        assert!(alpha_error.abs() <= TARGET, "{what}");
        assert!(lambda_error.abs() <= TARGET, "{what}");
        eprintln!("{what}");
    }
}
