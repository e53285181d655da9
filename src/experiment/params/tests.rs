//! Tests of the parameter table: defaults, domains, rules, messages and
//! the job-id stability of the serialised form.

use super::*;

#[test]
fn defaults_are_valid_reference_ribbon() {
    let p = SampleParams::default();
    p.validate().unwrap();
    assert!((p.inv_eps() - 20.0).abs() < 1e-9);
}

#[test]
fn bad_values_name_the_parameter() {
    let mut p = SampleParams {
        h_over_w: 0.0,
        ..Default::default()
    };
    assert_eq!(p.validate().unwrap_err().name, "h_over_w");
    p.h_over_w = 0.01;
    p.tension = f64::NAN;
    assert_eq!(p.validate().unwrap_err().name, "tension");
    p.tension = 0.005;
    p.poisson = 0.5;
    assert_eq!(p.validate().unwrap_err().name, "poisson");
    p.poisson = 0.3;
    p.nodes = 3;
    assert_eq!(p.validate().unwrap_err().name, "nodes");
}

#[test]
fn the_twist_takes_one_to_ten_thousand_steps() {
    let p = SampleParams {
        alpha_max: 150.0,
        alpha_step: 1e-300,
        ..Default::default()
    };
    let e = p.validate().unwrap_err();
    assert_eq!(e.name, "alpha_step");
    assert!(e.message.contains("at most 10000 twist steps"), "{e}");
    assert!(e.message.contains("0.015"), "{e}");
    let edge = SampleParams {
        alpha_step: 0.015,
        ..p.clone()
    };
    edge.validate().unwrap();
    let above = SampleParams {
        alpha_max: 1.0,
        alpha_step: 2.0,
        stress_alphas: vec![],
        ..p.clone()
    };
    let e = above.validate().unwrap_err();
    assert_eq!(e.name, "alpha_step");
    assert!(e.message.contains("must not exceed alpha_max = 1"), "{e}");
    SampleParams {
        alpha_step: 1.0,
        ..above
    }
    .validate()
    .unwrap();
}

#[test]
fn meshes_below_the_floor_are_refused_with_the_reason() {
    let aspect = SampleParams::default().aspect();
    assert_eq!(min_nodes(MeshKind::Random, aspect), 358);
    assert_eq!(min_nodes(MeshKind::Structured, aspect), 604);
    assert_eq!(min_nodes(MeshKind::Random, 1.2), 50);
    for (mesh, nodes) in [(MeshKind::Random, 357), (MeshKind::Structured, 603)] {
        let p = SampleParams {
            mesh,
            nodes,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "nodes");
        assert!(e.message.contains(&format!("between {}", nodes + 1)), "{e}");
        assert!(e.message.contains("bending calibration"), "{e}");
        SampleParams {
            nodes: nodes + 1,
            ..p
        }
        .validate()
        .unwrap();
    }
}

/// The floor is where samples start to run: at it (on short and long
/// ribbons, both mesh kinds) the calibration and the first equilibria
/// work; a random mesh with 4 nodes across the width fails.
#[test]
fn samples_run_from_the_mesh_floor() {
    let run = |mesh: MeshKind, aspect: f64, nodes: usize| {
        let p = SampleParams {
            length: aspect * 0.0254,
            mesh,
            nodes,
            alpha_max: 2.0,
            alpha_step: 2.0,
            stress_alphas: vec![],
            observe: Observe::Onset,
            ..Default::default()
        };
        crate::experiment::run_sample(&p, |_| {})
    };
    for mesh in [MeshKind::Random, MeshKind::Structured] {
        for aspect in [1.5, 3.0, 18.0] {
            let n = min_nodes(mesh, aspect);
            let r = run(mesh, aspect, n);
            assert!(r.is_ok(), "{mesh} L/W {aspect} at {n}: {:?}", r.err());
        }
    }
    // Below the floor validation refuses the sample; on such a mesh (4
    // nodes across at L/W = 18: 2 * 18 * 16 / sqrt(3) = 333 nodes) the
    // calibration has no hinge to measure.
    let p = SampleParams {
        nodes: 333,
        ..Default::default()
    };
    let e = run(MeshKind::Random, 18.0, 333).unwrap_err();
    assert!(e.to_string().contains("between 358"), "{e}");
    let mesh = crate::experiment::setup::sample_mesh(&p).unwrap();
    let (_, cal) = crate::experiment::setup::calibrated_ribbon(&p, mesh).unwrap();
    assert_eq!(cal.bend.hinges, 0);
    assert!(cal.bend.c.is_nan());
}

#[test]
fn quasistatic_serialises_without_the_dynamic_keys() {
    let p = SampleParams::default();
    let json = serde_json::to_value(&p).unwrap();
    for key in [
        "method",
        "time_step",
        "twist_rate",
        "damping",
        "imperfection",
        "newton_max_iterations",
        "line_search",
        "mesh_jitter",
        "probe",
        "probe_alpha",
    ] {
        assert!(json.get(key).is_none(), "{key} in {json}");
    }
    // Off, the line search is in the id; a probe reads back.
    let p2 = SampleParams {
        line_search: false,
        probe: Some(Probe::ExplicitStep),
        probe_alpha: Some(10.0),
        ..p.clone()
    };
    p2.validate().unwrap();
    let json2 = serde_json::to_value(&p2).unwrap();
    assert_eq!(json2["line_search"], false);
    assert_eq!(json2["probe"], "explicit_step");
    assert_eq!(serde_json::from_value::<SampleParams>(json2).unwrap(), p2);
    let bad = SampleParams {
        mesh_jitter: Some(0.5),
        ..p.clone()
    };
    assert_eq!(bad.validate().unwrap_err().name, "mesh_jitter");
    let bad = SampleParams {
        probe_alpha: Some(1.0),
        ..p.clone()
    };
    assert_eq!(bad.validate().unwrap_err().name, "probe_alpha");
    let d = p.clone().with_method(Method::Implicit);
    let json = serde_json::to_value(&d).unwrap();
    assert_eq!(json["method"], "implicit");
    assert_eq!(json["time_step"], DEFAULT_IMPLICIT_STEP);
    assert_eq!(json["damping"], DEFAULT_DAMPING);
    let back: SampleParams = serde_json::from_value(json).unwrap();
    assert_eq!(back, d);
    assert_eq!(d.with_method(Method::Quasistatic), p);
}

/// Every field is in the table, and each item reads back what it sets:
/// its default, and its choices by name.
#[test]
fn the_table_covers_every_field_and_round_trips() {
    let all = SampleParams {
        time_step: Some(1.0),
        twist_rate: Some(0.1),
        damping: Some(0.1),
        imperfection: Some(0.1),
        newton_max_iterations: Some(5),
        target_error: Some(0.01),
        mesh_jitter: Some(0.1),
        probe: Some(Probe::ExplicitStep),
        probe_alpha: Some(1.0),
        line_search: false,
        observe: Observe::Onset,
        method: Method::Implicit,
        onset_probe: 1.2,
        bend: BendModel::Shell,
        stress_onset_ratios: vec![1.25],
        ..Default::default()
    };
    let json = serde_json::to_value(&all).unwrap();
    let fields: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let mut names: Vec<&str> = PARAMS.iter().map(|p| p.name).collect();
    names.sort();
    assert_eq!(fields, names);
    for param in PARAMS {
        let mut p = SampleParams::default();
        if let Some(v) = (param.get)(&all) {
            (param.set)(&mut p, &v);
            assert_eq!((param.get)(&p), Some(v), "{}", param.name);
        }
        if let Domain::Choice(names) = param.spec.domain {
            for name in names {
                let v = (param.parse_word)(name).unwrap();
                (param.set)(&mut p, &v);
                assert_eq!((param.get)(&p), Some(v), "{}", param.name);
            }
        }
    }
    let sample: Vec<&str> = group(Group::Sample).map(|p| p.name).collect();
    assert_eq!(
        sample,
        [
            "h_over_w",
            "width",
            "length",
            "tension",
            "youngs_modulus",
            "poisson"
        ]
    );
}

/// A stored job without a parameter reads it back at its default.
#[test]
fn json_or_default_fills_left_out_parameters() {
    let stored = serde_json::to_value(SampleParams::default()).unwrap();
    let mesh = Param::named("mesh").unwrap();
    assert_eq!(mesh.json_or_default(&stored), "random");
    let method = Param::named("method").unwrap();
    assert!(stored.get("method").is_none());
    assert_eq!(method.json_or_default(&stored), "quasistatic");
    let step = Param::named("time_step").unwrap();
    assert!(step.json_or_default(&stored).is_null());
}

/// `onset_probe` is left out of the id at its default (so every earlier
/// id holds), in it otherwise, and refused outside (0, 10).
#[test]
fn onset_probe_is_in_the_id_only_when_set() {
    let p = SampleParams::default();
    assert_eq!(p.onset_probe, 1.06);
    assert!(serde_json::to_value(&p)
        .unwrap()
        .get("onset_probe")
        .is_none());
    let q = SampleParams {
        onset_probe: 1.2,
        ..p.clone()
    };
    q.validate().unwrap();
    let json = serde_json::to_value(&q).unwrap();
    assert_eq!(json["onset_probe"], 1.2);
    assert_eq!(serde_json::from_value::<SampleParams>(json).unwrap(), q);
    for bad in [0.0, 10.0, f64::NAN] {
        let e = SampleParams {
            onset_probe: bad,
            ..p.clone()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.name, "onset_probe");
    }
}

#[test]
fn dynamic_keys_need_a_dynamic_method() {
    let p = SampleParams {
        damping: Some(0.1),
        ..Default::default()
    };
    assert_eq!(p.validate().unwrap_err().name, "damping");
    let p = p.with_method(Method::Explicit);
    p.validate().unwrap();
    assert!(p.time_step.is_none(), "the explicit step stays a rule");
    let bad = SampleParams {
        twist_rate: Some(-1.0),
        ..p
    };
    assert_eq!(bad.validate().unwrap_err().name, "twist_rate");
}

/// `bend` is left out of the id at its default (hinges: every earlier id
/// holds), in it as `shell`, and read back from a sweep word.
#[test]
fn bend_is_in_the_id_only_when_shell() {
    let p = SampleParams::default();
    assert_eq!(p.bend, BendModel::Hinge);
    assert!(serde_json::to_value(&p).unwrap().get("bend").is_none());
    let q = SampleParams {
        bend: BendModel::Shell,
        ..p.clone()
    };
    q.validate().unwrap();
    let json = serde_json::to_value(&q).unwrap();
    assert_eq!(json["bend"], "shell");
    assert_eq!(serde_json::from_value::<SampleParams>(json).unwrap(), q);
    assert_eq!("shell".parse::<BendModel>(), Ok(BendModel::Shell));
    assert!("plate".parse::<BendModel>().is_err());
}

/// `method = "continuum"` reads only the strip's parameters: any other at
/// a value of its own is refused by name (a dynamic one with the
/// continuum's reason, not "applies only to implicit"), its id is new, and
/// a quasi-static id is what it was.
#[test]
fn the_continuum_reads_only_the_strip() {
    let p = SampleParams::default().with_method(Method::Continuum);
    p.validate().unwrap();
    let wider = SampleParams {
        h_over_w: 0.02,
        width: 0.05,
        length: 0.9,
        tension: 0.01,
        youngs_modulus: 1e9,
        poisson: 0.25,
        ..p.clone()
    };
    wider.validate().unwrap();
    let cases = [
        (
            "nodes",
            SampleParams {
                nodes: 3000,
                ..p.clone()
            },
        ),
        (
            "mesh",
            SampleParams {
                mesh: MeshKind::Structured,
                ..p.clone()
            },
        ),
        (
            "seed",
            SampleParams {
                seed: 2,
                ..p.clone()
            },
        ),
        (
            "alpha_max",
            SampleParams {
                alpha_max: 60.0,
                ..p.clone()
            },
        ),
        (
            "time_step",
            SampleParams {
                time_step: Some(1.0),
                ..p.clone()
            },
        ),
        (
            "target_error",
            SampleParams {
                target_error: Some(0.01),
                ..p.clone()
            },
        ),
    ];
    for (name, bad) in cases {
        let e = bad.validate().unwrap_err();
        assert_eq!(e.name, name);
        assert!(
            e.message.contains("continuum") && e.message.contains("no mesh"),
            "{e}"
        );
    }
    let json = serde_json::to_value(&p).unwrap();
    assert_eq!(json["method"], "continuum");
    assert!(json.get("time_step").is_none());
    let back: SampleParams = serde_json::from_value(json).unwrap();
    assert_eq!(back, p);
    assert_eq!(p.with_method(Method::Quasistatic), SampleParams::default());
    let e = "lsa".parse::<Method>().unwrap_err();
    for m in ["quasistatic", "implicit", "explicit", "continuum"] {
        assert!(e.contains(m), "{e}");
        assert_eq!(m.parse::<Method>().unwrap().as_str(), m);
    }
    assert!(!Method::Continuum.is_dynamic() && !Method::Continuum.is_quasistatic());
}
