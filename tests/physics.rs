//! Physics checks on small meshes: PHYSICS.md checks 1-6 (seconds each;
//! the convergence series to 24 000 nodes about a minute).

use ribbon::experiment::calibration::measure_stretch;
use ribbon::experiment::twist::run_twist;
use ribbon::experiment::SampleParams;
use ribbon::mechanics::StretchModel;
use ribbon::mesh::MeshKind;
use ribbon::validate::{self, helicoid::profile_errors};

#[test]
fn assembled_and_kernel_derivatives_match_finite_differences() {
    let report = validate::derivatives::run(500).unwrap();
    assert!(report.pass, "{}", report.figures);
}

#[test]
fn assembly_is_the_same_to_the_bit_on_one_thread_and_on_two() {
    // One thread scatters each element as it is evaluated; more evaluate
    // chunks in parallel first. Both must add the same terms in the same
    // order, for every kind of element.
    use ribbon::mechanics::BendModel;
    use ribbon::validate::derivatives::perturbed_ribbon;
    for (stretch, bend) in [
        (StretchModel::Springs, BendModel::Hinge),
        (StretchModel::Cst, BendModel::Shell),
    ] {
        let (r, q) = perturbed_ribbon(3000, stretch, bend, 7).unwrap();
        let m = &r.model;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut g, mut h) = (vec![0.0; m.n_unknowns], vec![0.0; m.pattern().nnz()]);
                let e = m.assemble(&q, false, &mut g, &mut h);
                let mut g_only = vec![0.0; m.n_unknowns];
                let e_only = m.gradient_into(&q, &mut g_only);
                (e, g, h, e_only, g_only)
            })
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.0, two.0, "{stretch:?} {bend:?}: energy");
        assert_eq!(one.1, two.1, "{stretch:?} {bend:?}: gradient");
        assert_eq!(one.2, two.2, "{stretch:?} {bend:?}: hessian");
        assert_eq!(one.3, two.3, "{stretch:?} {bend:?}: energy (gradient-only)");
        assert_eq!(one.4, two.4, "{stretch:?} {bend:?}: gradient-only form");
        // And the Hessian was filled: no unknown's diagonal entry is zero.
        assert!(m.pattern().diag.iter().all(|&s| one.2[s] != 0.0));
    }
}

#[test]
fn cst_is_exact_and_springs_lie_between_their_reuss_and_voigt_bounds() {
    for kind in [MeshKind::Random, MeshKind::Structured] {
        let mesh = validate::reference_mesh(2000, kind, 3).unwrap();
        let cst = measure_stretch(&mesh, StretchModel::Cst, 1.0 / 3.0, 1.0).unwrap();
        assert!(
            (cst.modulus - 1.0).abs() < 0.01,
            "{kind}: cst modulus {}",
            cst.modulus
        );
        assert!(
            (cst.poisson - 1.0 / 3.0).abs() < 0.005,
            "{kind}: cst poisson {}",
            cst.poisson
        );
        // The uncalibrated network against bounds from the mesh's geometry
        // alone (Reuss below, the laterally constrained Voigt above).
        let raw = measure_stretch(&mesh, StretchModel::Springs, 1.0 / 3.0, 1.0).unwrap();
        let b = validate::stretch::spring_bounds(&mesh);
        assert!(b.covers_free_length(), "{kind}: {b:?}");
        assert!(
            b.admit(raw.modulus),
            "{kind}: springs modulus {} outside {b:?}",
            raw.modulus
        );
        if kind == MeshKind::Structured {
            // Nearly equilateral: the Reuss bound is the lattice's own modulus
            // but for the half cells at the sides.
            assert!(b.lower > 0.99 && b.lower < 1.02, "{b:?}");
        }
        // A spring network's Poisson ratio is its own; it is near 1/3 on these meshes.
        assert!(
            (raw.poisson - 1.0 / 3.0).abs() < 0.05,
            "{kind}: springs poisson {}",
            raw.poisson
        );
    }
}

#[test]
fn bending_energies_of_cylinders_and_a_twist_match_the_plate() {
    // Against the plate (analytic): B/2 kappa^2 in cylinders, (1 - nu) B tau^2
    // in a twist, every triangle with three interior edges by its own area.
    let report = validate::bend::run(2000).unwrap();
    assert!(report.pass, "{}", report.figures);
    let nu = SampleParams::default().poisson;
    for kind in ["random", "structured"] {
        let f = &report.figures[kind];
        let shell = &f["shell"];
        for shape in ["cylinder_0", "cylinder_45", "cylinder_90", "twist"] {
            let r = shell["energy_over_plate"][shape].as_f64().unwrap();
            assert!((r - 1.0).abs() < 1e-2, "{kind} shell {shape}: {r}");
        }
        let nu_b = shell["nu_b"].as_f64().unwrap();
        assert!((nu_b - nu).abs() < 0.02 * nu, "{kind} shell nu_b {nu_b}");
        // The hinge's bending Poisson ratio is that of a lattice, near -1/3
        // (-0.43 to -0.36 on these meshes from 2 000 to 25 000 nodes), not nu.
        let hinge_nu_b = f["hinge"]["nu_b"].as_f64().unwrap();
        assert!(hinge_nu_b < -0.25, "{kind} hinge nu_b {hinge_nu_b}");
    }
    // The unbiased constant of the wrinkle direction is the equilateral 1/2.
    let c_y = report.figures["structured"]["hinge_constant"]["unbiased_c_curvature_y"]
        .as_f64()
        .unwrap();
    assert!((c_y - 0.5).abs() < 0.0025, "structured c_y = {c_y}");
}

#[test]
fn helicoid_matches_the_analytic_stress_profile_at_the_sizes_judged() {
    // The check's own rule, on the smallest mesh each model is judged on:
    // CST on the demo's 3 000 nodes, springs from SPRINGS_MIN_NODES.
    use validate::helicoid::{SPRINGS_MIN_NODES, TOLERANCE};
    for (stretch, nodes) in [
        (StretchModel::Cst, 3000),
        (StretchModel::Springs, SPRINGS_MIN_NODES),
    ] {
        let p = SampleParams {
            nodes,
            stretch,
            ..Default::default()
        };
        let results = profile_errors(&p, &[12.0, 20.0]).unwrap();
        for (alpha, max, _) in results {
            assert!(
                max < TOLERANCE,
                "{stretch} on {nodes} nodes, alpha = {alpha}: max error {max}"
            );
        }
    }
}

#[test]
fn untwisted_ribbon_carries_the_tension_everywhere() {
    let p = SampleParams {
        nodes: 2000,
        stretch: StretchModel::Cst,
        alpha_max: 2.0,
        alpha_step: 2.0,
        ..Default::default()
    };
    let run = run_twist(&p, |_| {}).unwrap();
    let untwisted = &run.steps[0];
    assert_eq!(untwisted.alpha, 0.0);
    for (x, s) in untwisted.profile.x.iter().zip(&untwisted.profile.sigma_yy) {
        // S_yy = T / (1 + T) under uniaxial tension.
        assert!(
            (s - 1.0 / (1.0 + p.tension)).abs() < 0.01,
            "x = {x}: sigma/T = {s}"
        );
    }
}

#[test]
fn newton_converges_in_few_iterations_along_the_twist() {
    let p = SampleParams {
        nodes: 1500,
        alpha_max: 20.0,
        alpha_step: 4.0,
        ..Default::default()
    };
    let mut seen = 0;
    let run = run_twist(&p, |_| seen += 1).unwrap();
    assert_eq!(seen, run.steps.len());
    assert_eq!(run.steps.len(), 6);
    for s in &run.steps {
        assert!(
            s.newton_iterations <= 12,
            "step {} took {} iterations",
            s.step,
            s.newton_iterations
        );
    }
    // Twist costs energy and relaxes the centreline tension.
    assert!(run.steps[5].energy_bend > run.steps[1].energy_bend);
    assert!(run.steps[5].sigma0_over_t < run.steps[1].sigma0_over_t);
}

#[test]
fn thin_ribbons_extrapolate_to_the_threshold_24() {
    // PHYSICS.md's thin-limit check (`validate thin-limit`) on the smallest
    // mesh it is run on here: alpha_c of ever thinner ribbons (T = 0.4 h/W)
    // extrapolated to eps -> 0 gives the analytic threshold 24 within 1.
    let report = validate::thin_limit::run(3000).unwrap();
    assert!(report.pass, "{}", report.figures);
    let alpha_0 = report.figures["alpha_0"].as_f64().unwrap();
    assert!((alpha_0 - 24.0).abs() <= 1.0, "alpha_0 = {alpha_0}");
}

#[test]
fn the_onset_converges_under_refinement_to_the_continuum() {
    // PHYSICS.md's convergence check (`validate convergence`, 3 000 to
    // 24 000 nodes): differences shrink on both discretisations, and the
    // structured CST's Richardson limit lies within 0.5 % of the infinite
    // strip's onset (the accuracy study's converged value on this ribbon,
    // 45 552 nodes, is 0.02 % from it; the finite length and clamps are
    // the rest of the allowance).
    let report = validate::convergence::run(3000).unwrap();
    assert!(report.pass, "{}", report.figures);
    let continuum = report.figures["continuum"]["alpha_c"].as_f64().unwrap();
    let series = report.figures["series"].as_array().unwrap();
    let cst = series
        .iter()
        .find(|s| s["mesh"] == "structured cst")
        .expect("a structured CST series");
    let limit = cst["alpha_c_richardson"].as_f64().unwrap();
    assert!(
        (limit / continuum - 1.0).abs() < 0.005,
        "Richardson {limit} against the continuum {continuum}"
    );
    let order = cst["alpha_c_order"].as_f64().unwrap();
    // Measured 2.5-2.7 on this lattice (resolution.rs), 0.2 on random springs.
    assert!(order > 1.5, "structured CST order {order}");
}
