//! Probe the 1D linear stability analysis: `cargo run --release --example lsa_probe -- H T [ELEMENTS]`.
use ribbon::lsa::{onset, LsaSettings, StripSpec};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let spec = StripSpec {
        h_over_w: a[0],
        tension: a[1],
        poisson: 1.0 / 3.0,
        aspect: 18.0,
    };
    let mut s = LsaSettings::default();
    if a.len() > 2 {
        s.elements = a[2] as usize;
    }
    if a.len() > 3 {
        s.transverse_prestress = a[3] > 0.0;
    }
    let t = std::time::Instant::now();
    match onset(&spec, &s) {
        Ok(r) => println!(
            "alpha_c {:.6} k {:.4} lambda/L {:.5} half {:.4} {} evals {} in {:.2} s",
            r.alpha_c,
            r.k,
            r.lambda_over_l,
            r.half_width,
            r.phase,
            r.evaluations,
            t.elapsed().as_secs_f64()
        ),
        Err(e) => println!("error: {e}"),
    }
}
