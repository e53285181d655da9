//! Diagnostic: follow the helicoid (no symmetry restriction) through a list
//! of confinements and, at each, print Newton's outcome, the two lowest
//! eigenvalues and the transverse stress profile `sigma_xx / (eta^2 T)`
//! across the width beside the helicoid's `-(1/4 - x^2)/2`, and write the
//! lowest mode's normal deflection per node to `/tmp/mode_ALPHA.csv`
//! (`x, y, X, Y, Z, w`). This is how the transverse buckling mode was found.
//!
//! `cargo run --release --example mode_dump -- H_OVER_W T NODES A1,A2,.. [springs|cst]`
use ribbon::experiment::params::SampleParams;
use ribbon::experiment::setup::{calibrated_ribbon, newton_settings, sample_mesh};
use ribbon::solver::newton::{minimize, NewtonWorkspace};
use ribbon::solver::stability::{lowest_eigenpair, LanczosSettings, Pencil, ShiftStart};
use ribbon::units;
use std::io::Write;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let hw: f64 = a[1].parse().unwrap();
    let t: f64 = a[2].parse().unwrap();
    let nodes: usize = a[3].parse().unwrap();
    let alphas: Vec<f64> = a[4].split(',').map(|s| s.parse().unwrap()).collect();
    let stretch = if a.len() > 5 {
        a[5].parse().unwrap()
    } else {
        ribbon::mechanics::StretchModel::Springs
    };
    let p = SampleParams {
        h_over_w: hw,
        tension: t,
        nodes,
        stretch,
        ..Default::default()
    };
    let mesh = sample_mesh(&p).unwrap();
    let (mut rb, _cal) = calibrated_ribbon(&p, mesh).unwrap();
    let mut ws = NewtonWorkspace::new(&rb.model, faer::Par::Seq).unwrap();
    let settings = newton_settings(&rb);
    let mass = rb.lumped_mass();
    let mut q = rb.helicoid();
    let l = rb.length();
    for &alpha in &alphas {
        let theta = units::theta_for_alpha(alpha, t, 1.0, l);
        q = rb.rotate_by(&q, theta - rb.theta);
        rb.set_twist(theta);
        let rep = minimize(&rb.model, &mut q, &settings, &mut ws);
        let hess = ws.hessian().to_vec();
        let pencil = Pencil {
            model: &rb.model,
            hess: &hess,
            mass: &mass,
        };
        let pair = lowest_eigenpair(
            pencil,
            ws.cholesky(),
            None,
            ShiftStart::Unshifted(1e-8),
            &LanczosSettings::default(),
        )
        .unwrap();
        println!(
            "alpha {alpha} eta {:.4} conv {} it {} g {:.2e} tol {:.2e} lambda {:.4e} second {:.4e}",
            units::eta(theta, 1.0, l),
            rep.converged(),
            rep.iterations,
            rep.gradient_norm,
            settings.gradient_tolerance,
            pair.value,
            pair.second
        );
        {
            use ribbon::mechanics::cst::{green_strain, PlaneStress, TriangleRest};
            let xx = rb.model.positions(&q);
            let law = PlaneStress::new(1.0, rb.elasticity.poisson);
            let nb = 11;
            let mut sum = vec![0.0; nb];
            let mut ar = vec![0.0; nb];
            for t in &rb.mesh.triangles {
                let pp = [
                    rb.mesh.nodes[t[0]],
                    rb.mesh.nodes[t[1]],
                    rb.mesh.nodes[t[2]],
                ];
                let c = [
                    (pp[0][0] + pp[1][0] + pp[2][0]) / 3.0,
                    (pp[0][1] + pp[1][1] + pp[2][1]) / 3.0,
                ];
                if c[1].abs() > l / 6.0 {
                    continue;
                }
                let rest = TriangleRest::new(pp);
                let f = rest.deformation_gradient([&xx[t[0]], &xx[t[1]], &xx[t[2]]]);
                let st = law.stress(&green_strain(&f));
                let b = (((c[0] + 0.5) * nb as f64) as usize).min(nb - 1);
                sum[b] += st[(0, 0)] * rest.area;
                ar[b] += rest.area;
            }
            let eta = units::eta(theta, 1.0, l);
            print!("  sxx/(eta^2 T):");
            for b in 0..nb {
                print!(" {:+.3}", sum[b] / ar[b] / (eta * eta * t));
            }
            println!();
            print!("  theory  T-part:");
            for b in 0..nb {
                let xc = -0.5 + (b as f64 + 0.5) / nb as f64;
                print!(" {:+.3}", -0.5 * (0.25 - xc * xc));
            }
            println!();
        }
        let w = rb.mode_deflection(&q, &pair.vector);
        let x = rb.model.positions(&q);
        let mut f = std::fs::File::create(format!("/tmp/mode_{alpha}.csv")).unwrap();
        writeln!(f, "x,y,X,Y,Z,w").unwrap();
        for (i, n) in rb.mesh.nodes.iter().enumerate() {
            writeln!(
                f,
                "{},{},{},{},{},{}",
                n[0], n[1], x[i][0], x[i][1], x[i][2], w[i]
            )
            .unwrap();
        }
    }
}
