use super::*;
use crate::mesh::MeshKind;

const GOOD: &str = r#"
campaign = "t"

[fixed]
length = 0.457
nodes = 2000
alpha_max = 64
alpha_step = 2
stress_alphas = [30, 40, 50, 60]

[grid]
h_over_w = { values = [0.005, 0.01] }
width = 0.0254
tension = { logspace = [0.001, 0.01, 3] }
"#;

fn parse_str(text: &str) -> Result<Sweep, SweepError> {
    parse(Path::new("bad.toml"), text)
}

/// Parse, expect an error, check it names the key, and return its message.
fn refused(text: &str, key: &str, expect_in_message: &str) -> SweepError {
    let e = parse_str(text).expect_err("sweep should be refused");
    assert_eq!(e.file, Path::new("bad.toml"));
    assert_eq!(e.key.as_deref(), Some(key), "wrong key in: {e}");
    assert!(
        e.message.contains(expect_in_message),
        "message {:?} lacks {:?}",
        e.message,
        expect_in_message
    );
    let shown = e.to_string();
    assert!(shown.starts_with("bad.toml"), "{shown}");
    assert!(shown.contains(&format!("`{key}`")), "{shown}");
    e
}

#[test]
fn good_grid_expands_in_order() {
    let s = parse_str(GOOD).unwrap();
    assert_eq!(s.campaign, "t");
    assert_eq!(s.jobs.len(), 6);
    let t: Vec<f64> = s.jobs.iter().map(|j| j.params.tension).collect();
    assert_eq!(
        t,
        vec![0.001, 0.00316227766017, 0.01, 0.001, 0.00316227766017, 0.01]
    );
    assert_eq!(s.jobs[0].params.h_over_w, 0.005);
    assert_eq!(s.jobs[5].params.h_over_w, 0.01);
    for j in &s.jobs {
        assert_eq!(j.params.nodes, 2000);
        assert_eq!(j.params.alpha_max, 64.0);
        assert_eq!(j.id, job_id(&j.params));
        j.params.validate().unwrap();
    }
}

#[test]
fn linspace_replicas_and_ribbon_overrides() {
    let s = parse_str(
        r#"
campaign = "r"
[fixed]
alpha_max = 60
seed = 7
replicas = 2
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = { linspace = [0.001, 0.003, 3] }
[[ribbon]]
h_over_w = 0.01
width = 0.0508
nodes = 22500
mesh = "structured"
tension = [0.002]
"#,
    )
    .unwrap();
    assert_eq!(s.jobs.len(), 8);
    let t: Vec<f64> = s.jobs[..6].iter().map(|j| j.params.tension).collect();
    assert_eq!(t, vec![0.001, 0.001, 0.002, 0.002, 0.003, 0.003]);
    let seeds: Vec<u64> = s.jobs[..2].iter().map(|j| j.params.seed).collect();
    assert_eq!(seeds, vec![7, 8]);
    assert_eq!(s.jobs[0].params.nodes, SampleParams::default().nodes);
    assert_eq!(s.jobs[7].params.nodes, 22500);
    assert_eq!(s.jobs[7].params.mesh, MeshKind::Structured);
    assert_ne!(s.jobs[0].id, s.jobs[1].id);
}

#[test]
fn same_text_same_ids() {
    let a = parse_str(GOOD).unwrap();
    let b = parse_str(&GOOD.replace("nodes = 2000\n", "")).unwrap();
    let c = parse_str(GOOD).unwrap();
    let ids = |s: &Sweep| s.jobs.iter().map(|j| j.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&a), ids(&c));
    assert_ne!(ids(&a), ids(&b));
    // Writing 64 or 64.0 is the same parameter.
    let d = parse_str(&GOOD.replace("alpha_max = 64", "alpha_max = 64.0")).unwrap();
    assert_eq!(ids(&a), ids(&d));
}

// ---- malformed sweeps -------------------------------------------------

#[test]
fn broken_toml_reports_line_and_column() {
    let e = parse_str("campaign = \"x\"\n[grid\nh_over_w = 0.01\n").unwrap_err();
    assert!(e.message.starts_with("invalid TOML"), "{e}");
    assert_eq!(e.position.map(|p| p.0), Some(2), "{e}");
    assert!(e.to_string().starts_with("bad.toml:2:"), "{e}");
}

#[test]
fn missing_campaign() {
    refused(&GOOD.replace("campaign = \"t\"", ""), "campaign", "missing");
}

#[test]
fn bad_campaign_name() {
    refused(
        &GOOD.replace("\"t\"", "\"\""),
        "campaign",
        "expected a name",
    );
    refused(
        &GOOD.replace("\"t\"", "\"a b\""),
        "campaign",
        "expected a name",
    );
    refused(&GOOD.replace("\"t\"", "3"), "campaign", "expected a string");
}

#[test]
fn unknown_top_level_key() {
    let e = refused(&format!("colour = 1\n{GOOD}"), "colour", "unknown key");
    assert!(e
        .message
        .contains("campaign, description, fixed, grid, ribbon"));
    assert!(e.position.is_some());
}

#[test]
fn unknown_fixed_key() {
    refused(
        &GOOD.replace("nodes = 2000", "node = 2000"),
        "fixed.node",
        "unknown key; expected one of length",
    );
}

#[test]
fn unknown_grid_key_and_axis_form() {
    refused(
        &GOOD.replace("width = 0.0254", "width = 0.0254\nwidht = 1"),
        "grid.widht",
        "unknown key",
    );
    refused(
        &GOOD.replace("logspace", "geomspace"),
        "grid.tension.geomspace",
        "expected one of values, linspace, logspace",
    );
}

#[test]
fn wrong_types() {
    refused(
        &GOOD.replace("nodes = 2000", "nodes = \"2000\""),
        "fixed.nodes",
        "got a string",
    );
    refused(
        &GOOD.replace("nodes = 2000", "nodes = 2000.5"),
        "fixed.nodes",
        "got a float",
    );
    refused(
        &GOOD.replace("width = 0.0254", "width = true"),
        "grid.width",
        "got a boolean",
    );
    refused(
        &GOOD.replace("[fixed]", "[fixed]\nmirror = 1"),
        "fixed.mirror",
        "expected true or false",
    );
    refused(
        &GOOD.replace("[fixed]", "[fixed]\nmesh = \"hex\""),
        "fixed.mesh",
        "unknown mesh kind",
    );
}

#[test]
fn negative_values() {
    refused(
        &GOOD.replace("width = 0.0254", "width = -0.0254"),
        "grid.width",
        "a positive width",
    );
    refused(
        &GOOD.replace("[0.001, 0.01, 3]", "[-0.001, 0.01, 3]"),
        "grid.tension.logspace[0]",
        "got -0.001",
    );
    refused(
        &GOOD.replace("length = 0.457", "length = -1"),
        "fixed.length",
        "positive length",
    );
}

#[test]
fn nan_and_inf_values() {
    refused(
        &GOOD.replace("[0.005, 0.01]", "[0.005, nan]"),
        "grid.h_over_w.values[1]",
        "got NaN",
    );
    refused(
        &GOOD.replace("alpha_max = 64", "alpha_max = inf"),
        "fixed.alpha_max",
        "got inf",
    );
    refused(
        &GOOD.replace("width = 0.0254", "width = -inf"),
        "grid.width",
        "got -inf",
    );
}

#[test]
fn thickness_ratio_at_or_above_one() {
    refused(
        &GOOD.replace("[0.005, 0.01]", "[0.005, 1.0]"),
        "grid.h_over_w.values[1]",
        "in (0, 1)",
    );
    refused(
        &GOOD.replace("[0.005, 0.01]", "[1.5]"),
        "grid.h_over_w.values[0]",
        "got 1.5",
    );
}

#[test]
fn empty_grids() {
    refused(
        &GOOD.replace("[0.005, 0.01]", "[]"),
        "grid.h_over_w.values",
        "non-empty",
    );
    refused(
        "campaign = \"x\"\n[fixed]\nnodes = 100\n",
        "grid",
        "expected a [grid] table or at least one [[ribbon]]",
    );
    refused("campaign = \"x\"\nribbon = []\n", "ribbon", "at least one");
    refused(
        &GOOD.replace("[0.001, 0.01, 3]", "[0.001, 0.01, 0]"),
        "grid.tension.logspace[2]",
        "point count",
    );
}

#[test]
fn missing_axis() {
    refused(
        &GOOD.replace("width = 0.0254\n", ""),
        "grid.width",
        "missing",
    );
}

#[test]
fn grid_too_large() {
    let text = GOOD
        .replace(
            "{ values = [0.005, 0.01] }",
            "{ linspace = [0.001, 0.1, 400] }",
        )
        .replace("[0.001, 0.01, 3]", "[0.001, 0.01, 300]");
    let e = refused(&text, "grid", "at most 100000 jobs");
    assert!(e.message.contains("120000"), "{e}");
    // A single huge axis is refused before it is built.
    refused(
        &GOOD.replace("[0.001, 0.01, 3]", "[0.001, 0.01, 1000000000]"),
        "grid.tension.logspace[2]",
        "point count in 1..=100000",
    );
}

#[test]
fn many_lists_are_counted_before_they_are_built() {
    // Seven lists of ten values: 10^7 combinations. Building them first
    // took gigabytes (and aborted the process past six lists); the count
    // alone refuses them, naming the keys that multiply.
    let tens = |key: &str, base: f64, step: f64| {
        let v: Vec<String> = (0..10)
            .map(|i| (base + step * i as f64).to_string())
            .collect();
        format!("{key} = [{}]\n", v.join(", "))
    };
    let mut text = String::from(
        "campaign = \"t\"\n[[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = [0.001, 0.002]\n",
    );
    text += &tens("nodes", 1000.0, 1.0);
    text += &tens("alpha_max", 60.0, 1.0);
    text += &tens("alpha_step", 1.0, 0.1);
    text += &tens("youngs_modulus", 1e9, 1e9);
    text += &tens("poisson", 0.1, 0.01);
    text += &tens("length", 0.3, 0.01);
    text += &tens("newton_max_iterations", 10.0, 1.0);
    let start = std::time::Instant::now();
    let e = refused(&text, "ribbon[0]", "at most 100000 jobs");
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
    assert!(e.message.contains("expands to 20000000"), "{e}");
    assert!(
        e.message.contains(
            "tension 2 x nodes 10 x alpha_max 10 x alpha_step 10 x youngs_modulus 10 x poisson 10 x length 10 x newton_max_iterations 10"
        ),
        "{e}"
    );
    // Across blocks the total counts, and the largest block is named.
    let block = "[[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = { linspace = [0.001, 0.01, 60000] }\n";
    let two = format!(
        "campaign = \"t\"\n{block}{}",
        block.replace("0.01\nwidth", "0.02\nwidth")
    );
    let e = refused(
        &two,
        "ribbon[0]",
        "expands to 120000 (60000 from `ribbon[0]` alone)",
    );
    assert!(e.message.contains("multiplies tension 60000"), "{e}");
}

#[test]
fn duplicate_points() {
    refused(
        &GOOD.replace("[0.005, 0.01]", "[0.01, 0.01]"),
        "grid.h_over_w.values[1]",
        "duplicate point",
    );
    let text = r#"
campaign = "d"
[fixed]
alpha_max = 60
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = [0.001, 0.002]
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = [0.002]
"#;
    let e = refused(text, "ribbon[1]", "duplicate point");
    assert!(e.message.contains("ribbon[0]"), "{e}");
}

#[test]
fn seeds_belong_in_fixed() {
    refused(
        &GOOD.replace("width = 0.0254", "width = 0.0254\nseed = 3"),
        "grid.seed",
        "set once, in [fixed]",
    );
    refused(
        &GOOD.replace("[fixed]", "[fixed]\nreplicas = 0"),
        "fixed.replicas",
        "1..=10000",
    );
    refused(
        &GOOD.replace("[fixed]", "[fixed]\nseed = -1"),
        "fixed.seed",
        "non-negative",
    );
    refused(
        &GOOD.replace("[fixed]", "[fixed]\ntension = 0.01"),
        "fixed.tension",
        "is an axis",
    );
}

#[test]
fn cross_field_errors_name_the_setting_key() {
    // length must exceed width: reported on the key that set the length.
    refused(
        &GOOD.replace("length = 0.457", "length = 0.02"),
        "fixed.length",
        "must exceed the width",
    );
    // A ribbon override is named as such.
    let text = r#"
campaign = "o"
[fixed]
alpha_max = 60
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.001
alpha_max = 20
"#;
    refused(text, "fixed.stress_alphas", "up to alpha_max = 20");
    // stress confinements past a fixed alpha_max are refused too.
    refused(
        "campaign = \"x\"\n[fixed]\nalpha_max = 20\n[grid]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.005\n",
        "fixed.stress_alphas",
        "never reaches it",
    );
}

#[test]
fn axis_shape_errors() {
    refused(
        &GOOD.replace("[0.001, 0.01, 3]", "[0.001, 0.01]"),
        "grid.tension.logspace",
        "expected [first, last, count]",
    );
    refused(
        &GOOD.replace("[0.001, 0.01, 3]", "[0.001, 0.01, 1]"),
        "grid.tension.logspace[2]",
        "count of 1 needs first == last",
    );
    refused(
        &GOOD.replace(
            "{ logspace = [0.001, 0.01, 3] }",
            "{ values = [0.001], logspace = [0.001, 0.01, 3] }",
        ),
        "grid.tension",
        "exactly one of",
    );
    refused(
        &GOOD.replace("{ logspace = [0.001, 0.01, 3] }", "\"0.01\""),
        "grid.tension",
        "got a string",
    );
}

#[test]
fn ribbon_must_be_array_of_tables() {
    refused(
        "campaign = \"x\"\n[ribbon]\nh_over_w = 0.01\n",
        "ribbon",
        "expected an array of tables",
    );
    refused(
        "campaign = \"x\"\nribbon = [1]\n",
        "ribbon[0]",
        "expected a table",
    );
}

#[test]
fn unreadable_file() {
    let e = load(Path::new("/nonexistent/sweep.toml")).unwrap_err();
    assert!(e.message.contains("cannot read"), "{e}");
    assert_eq!(e.key, None);
}

#[test]
fn shipped_sweeps_expand() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let demo = load(&root.join("sweeps/demo.toml")).unwrap();
    assert!((8..=12).contains(&demo.jobs.len()), "{}", demo.jobs.len());
    let inv: Vec<f64> = demo.jobs.iter().map(|j| j.params.inv_eps()).collect();
    let (lo, hi) = inv
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi / lo > 10.0, "demo spans {lo}..{hi}");
    assert!(demo.jobs.iter().all(|j| j.params.nodes <= 3000));

    let paper = load(&root.join("sweeps/paper.toml")).unwrap();
    assert_eq!(paper.jobs.len(), 96);
    for j in &paper.jobs {
        let p = &j.params;
        assert_eq!(p.length, 0.457);
        assert_eq!(p.youngs_modulus, 3.4e9);
        assert!((p.poisson - 1.0 / 3.0).abs() < 1e-15);
        let expected_nodes = if p.width == 0.0508 { 22500 } else { 11250 };
        assert_eq!(p.nodes, expected_nodes);
        assert!(
            p.tension < 1.0 / 30.0,
            "T = {} outside the phase",
            p.tension
        );
    }
    let ribbons: std::collections::BTreeSet<(u64, u64)> = paper
        .jobs
        .iter()
        .map(|j| (j.params.width.to_bits(), j.params.h_over_w.to_bits()))
        .collect();
    assert_eq!(ribbons.len(), 6);
    let inv: Vec<f64> = paper.jobs.iter().map(|j| j.params.inv_eps()).collect();
    let lo = inv.iter().cloned().fold(f64::MAX, f64::min);
    let hi = inv.iter().cloned().fold(0.0, f64::max);
    // From 1/eps ~ 2 up to the edge of the longitudinal phase (about 100
    // for h/W = 0.005 at L/W = 18, 160 for the 5.08 cm ribbons).
    assert!(lo < 3.0 && hi > 100.0, "paper spans {lo}..{hi}");

    let strips = load(&root.join("sweeps/continuum.toml")).unwrap();
    assert_eq!(strips.jobs.len(), 1000);
    let inv: Vec<f64> = strips.jobs.iter().map(|j| j.params.inv_eps()).collect();
    let lo = inv.iter().cloned().fold(f64::MAX, f64::min);
    let hi = inv.iter().cloned().fold(0.0, f64::max);
    assert!(
        (lo - 1.0).abs() < 1e-9 && (hi - 1e4).abs() < 1e-6,
        "{lo}..{hi}"
    );
    assert!(strips
        .jobs
        .iter()
        .all(|j| j.params.method == crate::experiment::Method::Continuum));

    // Every (ribbon, tension) of the onset-methods study four ways: the
    // quasi-static protocol and implicit dynamics at three rates.
    let methods = load(&root.join("sweeps/onset-methods.toml")).unwrap();
    assert_eq!(methods.jobs.len(), 96);
    let mut ways: std::collections::BTreeMap<String, Vec<Option<f64>>> = Default::default();
    for j in &methods.jobs {
        let p = &j.params;
        let key = format!("{} {:e}", p.h_over_w, p.tension);
        let rate = p.method.is_dynamic().then(|| p.twist_rate_or_default());
        ways.entry(key).or_default().push(rate);
    }
    assert_eq!(ways.len(), 24);
    for (key, mut rates) in ways {
        rates.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(rates, [None, Some(2.5e-4), Some(1e-3), Some(4e-3)], "{key}");
    }
    let inv: Vec<f64> = methods.jobs.iter().map(|j| j.params.inv_eps()).collect();
    let lo = inv.iter().cloned().fold(f64::MAX, f64::min);
    let hi = inv.iter().cloned().fold(0.0, f64::max);
    assert!(
        (lo - 2.0).abs() < 1e-9 && (hi - 65.0).abs() < 1e-9,
        "{lo}..{hi}"
    );
}

#[test]
fn list_valued_block_keys_are_axes() {
    let text = r#"
campaign = "t"
[fixed]
alpha_max = 64
[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = [0.001, 0.002]
nodes = [1500, 3000, 6000]
mesh = ["random", "structured"]
stress_alphas = [30, 40]
"#;
    let s = parse_str(text).unwrap();
    // 2 tensions x 3 node counts x 2 meshes, the lists in file order
    // (later lists fastest) inside each tension.
    assert_eq!(s.jobs.len(), 12);
    let first: Vec<(usize, MeshKind)> = s.jobs[..6]
        .iter()
        .map(|j| (j.params.nodes, j.params.mesh))
        .collect();
    assert_eq!(
        first,
        vec![
            (1500, MeshKind::Random),
            (1500, MeshKind::Structured),
            (3000, MeshKind::Random),
            (3000, MeshKind::Structured),
            (6000, MeshKind::Random),
            (6000, MeshKind::Structured),
        ]
    );
    for j in &s.jobs {
        // An array-valued key stays one value.
        assert_eq!(j.params.stress_alphas, vec![30.0, 40.0]);
    }
    assert!(s.jobs[..6].iter().all(|j| j.params.tension == 0.001));
}

#[test]
fn list_valued_keys_are_checked_per_value() {
    let base = r#"
campaign = "t"
[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.001
"#;
    refused(
        &format!("{base}nodes = [1500, 10]\n"),
        "ribbon[0].nodes[1]",
        "node count in 50..=2000000",
    );
    refused(
        &format!("{base}nodes = [1500, 3000, 1500]\n"),
        "ribbon[0].nodes[2]",
        "duplicate value",
    );
    refused(&format!("{base}mesh = []\n"), "ribbon[0].mesh", "non-empty");
    // A cross-field error names the list entry that set the value.
    refused(
        &format!("{base}method = [\"quasistatic\", \"explicit\"]\ntime_step = [0.01, 0.02]\n"),
        "ribbon[0].time_step[0]",
        "",
    );
}

const AUTO: &str = r#"
campaign = "t"
[fixed]
mesh = "structured"
stretch = "cst"
nodes = "auto"
target_error = 0.01
[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
"#;

#[test]
fn auto_nodes_are_sized_by_the_resolution_model() {
    let s = parse_str(AUTO).unwrap();
    let p = &s.jobs[0].params;
    let chosen = crate::experiment::resolution::auto_nodes(p, 0.01).unwrap();
    assert_eq!(p.nodes, chosen.nodes);
    assert_eq!(p.target_error, Some(0.01));
    // The automatic job is told apart from the same count given by hand.
    let by_hand = SampleParams {
        target_error: None,
        ..p.clone()
    };
    assert_ne!(s.jobs[0].id, job_id(&by_hand));
    // Tighter targets in a list (a block key): finer meshes.
    let s = parse_str(&format!(
        "{}target_error = [0.03, 0.01, 0.003]\n",
        AUTO.replace("target_error = 0.01\n", "")
    ))
    .unwrap();
    let n: Vec<usize> = s.jobs.iter().map(|j| j.params.nodes).collect();
    assert_eq!(n.len(), 3);
    assert!(n[0] < n[1] && n[1] < n[2], "{n:?}");
}

#[test]
fn auto_nodes_errors_name_the_key() {
    refused(
        &AUTO.replace("mesh = \"structured\"", "mesh = \"random\""),
        "fixed.nodes",
        "error law was measured",
    );
    refused(
        &AUTO.replace("nodes = \"auto\"", "nodes = \"fine\""),
        "fixed.nodes",
        "or \"auto\"",
    );
    // A target with nothing to size.
    refused(
        &AUTO.replace("nodes = \"auto\"", "nodes = 3000"),
        "fixed.target_error",
        "automatic meshes only",
    );
    refused(
        &format!("{}nodes = 3000\ntarget_error = 0.02\n", AUTO),
        "ribbon[0].target_error",
        "automatic meshes only",
    );
    // A [fixed] target does not stick to a block that gives its count.
    let s = parse_str(&format!("{AUTO}nodes = 3000\n")).unwrap();
    assert_eq!(s.jobs[0].params.nodes, 3000);
    assert_eq!(s.jobs[0].params.target_error, None);
}

#[test]
fn stability_keys_set_the_params_and_are_checked() {
    let s = parse_str(
        r#"
campaign = "s"
[fixed]
nodes = 800
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
line_search = false
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
mesh = "structured"
mesh_jitter = 0.2
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
probe = "explicit_step"
probe_alpha = 10
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
line_search = true
"#,
    )
    .unwrap();
    let p: Vec<&SampleParams> = s.jobs.iter().map(|j| &j.params).collect();
    assert!(!p[0].line_search);
    assert_eq!(p[1].mesh_jitter, Some(0.2));
    assert_eq!(
        p[2].probe,
        Some(crate::experiment::params::Probe::ExplicitStep)
    );
    assert_eq!(p[2].probe_alpha, Some(10.0));
    // line_search = true is the default: the job id of a plain job.
    let plain = SampleParams {
        nodes: 800,
        h_over_w: 0.01,
        width: 0.0254,
        tension: 0.005,
        ..Default::default()
    };
    assert_eq!(p[3], &plain);
    assert_ne!(s.jobs[0].id, s.jobs[3].id);
    let base = "campaign = \"s\"\n[[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.005\n";
    refused(
        &format!("{base}mesh_jitter = 0.5\n"),
        "ribbon[0].mesh_jitter",
        "[0, 0.4]",
    );
    refused(
        &format!("{base}probe = \"implicit\"\n"),
        "ribbon[0].probe",
        "explicit_step",
    );
    refused(
        &format!("{base}probe_alpha = 3\n"),
        "ribbon[0].probe_alpha",
        "probe job",
    );
}

/// `onset_probe`, a parameter added by its table item alone, is a sweep key
/// with its domain, and left out of the id at its default.
#[test]
fn onset_probe_is_a_key_with_its_domain() {
    let base = parse_str(GOOD).unwrap();
    let at_default = parse_str(&GOOD.replace("[fixed]", "[fixed]\nonset_probe = 1.06")).unwrap();
    assert_eq!(base.jobs[0].id, at_default.jobs[0].id);
    let set = parse_str(&GOOD.replace("[fixed]", "[fixed]\nonset_probe = 1.2")).unwrap();
    assert_eq!(set.jobs[0].params.onset_probe, 1.2);
    assert_ne!(base.jobs[0].id, set.jobs[0].id);
    refused(
        &GOOD.replace("[fixed]", "[fixed]\nonset_probe = 0"),
        "fixed.onset_probe",
        "expected a multiple of the continuum onset in (0, 10), got 0",
    );
}

const CONTINUUM: &str = r#"
campaign = "strip"
[fixed]
method = "continuum"
poisson = 0.3
[[ribbon]]
h_over_w = [0.001, 0.01]
width = 0.0254
tension = { logspace = [0.0001, 0.01, 3] }
"#;

#[test]
fn continuum_jobs_expand_with_the_strips_parameters_only() {
    let s = parse_str(CONTINUUM).unwrap();
    assert_eq!(s.jobs.len(), 6);
    for j in &s.jobs {
        assert_eq!(j.params.method, crate::experiment::Method::Continuum);
        assert_eq!(j.params.poisson, 0.3);
        let quasistatic = SampleParams {
            method: crate::experiment::Method::Quasistatic,
            ..j.params.clone()
        };
        assert_ne!(j.id, job_id(&quasistatic));
        assert!(params_json(&j.params).contains("\"method\":\"continuum\""));
    }
    // A key the strip would ignore is refused where it was written, even at
    // its default, and `nodes = "auto"` says why.
    refused(
        &CONTINUUM.replace("poisson = 0.3", "poisson = 0.3\nnodes = 11250"),
        "fixed.nodes",
        "does not apply to method \"continuum\"",
    );
    refused(
        &CONTINUUM.replace("poisson = 0.3", "nodes = \"auto\""),
        "fixed.nodes",
        "sizes a mesh",
    );
    refused(
        &format!("{CONTINUUM}alpha_max = 60\n"),
        "ribbon[0].alpha_max",
        "no mesh",
    );
    refused(
        &CONTINUUM.replace("poisson = 0.3", "replicas = 2"),
        "fixed",
        "random choice",
    );
    // Mixed with mesh jobs in another block, each method keeps its keys.
    let mixed = format!(
        "{CONTINUUM}[[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.002\nmethod = \"quasistatic\"\nnodes = 3000\n"
    );
    let s = parse_str(&mixed).unwrap();
    assert_eq!(s.jobs.len(), 7);
    assert_eq!(s.jobs[6].params.nodes, 3000);
}
