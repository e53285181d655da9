use super::*;

fn spec(kind: MeshKind, target: usize, w: f64, l: f64, seed: u64, mirror: bool) -> MeshSpec {
    MeshSpec {
        width: w,
        length: l,
        target_nodes: target,
        kind,
        seed,
        mirror,
    }
}

fn all_specs() -> Vec<MeshSpec> {
    let mut v = Vec::new();
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for mirror in [false, true] {
            v.push(spec(kind, 2000, 1.0, 4.0, 7, mirror));
            v.push(spec(kind, 11250, 1.0, 18.0, 7, mirror));
            v.push(spec(kind, 60, 0.3, 0.5, 1, mirror));
        }
    }
    v
}

/// All structural invariants of a mesh.
fn check(m: &Mesh) {
    let n = m.nodes.len();
    let (w2, l2) = (m.width / 2.0, m.length / 2.0);
    for p in &m.nodes {
        assert!(p[0].abs() <= w2 && p[1].abs() <= l2, "node {p:?} outside");
    }
    // Orientation and area.
    let mut area = 0.0;
    for (t, tri) in m.triangles.iter().enumerate() {
        assert!(tri.iter().all(|&i| i < n));
        assert!(tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2]);
        let a = m.triangle_area(t);
        assert!(a > 0.0, "triangle {t} {tri:?} area {a}");
        area += a;
    }
    let full = m.width * m.length;
    assert!((area - full).abs() <= 1e-9 * full, "area {area} vs {full}");
    // Euler characteristic of a disk.
    let chi = n as i64 - m.edges.len() as i64 + m.triangles.len() as i64;
    assert_eq!(chi, 1);
    // Edges sorted, unique, i < j.
    assert!(m.edges.iter().all(|e| e[0] < e[1]));
    assert!(m.edges.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(m.edges.len(), m.edge_triangles.len());
    // Every node used.
    let mut used = vec![false; n];
    m.triangles.iter().flatten().for_each(|&i| used[i] = true);
    assert!(used.iter().all(|&u| u));
    // Edge triangles and hinges.
    let has_directed = |t: usize, a: usize, b: usize| {
        let tri = m.triangles[t];
        (0..3).any(|k| tri[k] == a && tri[(k + 1) % 3] == b)
    };
    let mut hinge_iter = m.hinges.iter();
    let mut boundary_nodes = vec![false; n];
    for (e, (edge, et)) in m.edges.iter().zip(&m.edge_triangles).enumerate() {
        let [a, b] = *edge;
        let t0 = et[0].expect("slot 0 always set");
        match et[1] {
            None => {
                assert!(has_directed(t0, a, b) || has_directed(t0, b, a));
                boundary_nodes[a] = true;
                boundary_nodes[b] = true;
            }
            Some(t1) => {
                assert!(has_directed(t0, a, b), "edge {e}");
                assert!(has_directed(t1, b, a), "edge {e}");
                let h = hinge_iter.next().expect("hinge for interior edge");
                assert_eq!(h.edge, [a, b]);
                let [c, d] = h.wings;
                let sorted = |mut t: [usize; 3]| {
                    t.sort();
                    t
                };
                assert_eq!(sorted(m.triangles[t0]), sorted([a, b, c]));
                assert_eq!(sorted(m.triangles[t1]), sorted([a, b, d]));
                // Orientation rule: (a, b, c) and (b, a, d) counter-clockwise.
                assert!(signed_area([m.nodes[a], m.nodes[b], m.nodes[c]]) > 0.0);
                assert!(signed_area([m.nodes[b], m.nodes[a], m.nodes[d]]) > 0.0);
            }
        }
    }
    assert!(
        hinge_iter.next().is_none(),
        "more hinges than interior edges"
    );
    let n_interior_edges = m.edge_triangles.iter().filter(|e| e[1].is_some()).count();
    assert_eq!(m.hinges.len(), n_interior_edges);
    // Boundary nodes on the rectangle, and boundary edges along its sides.
    for (i, &b) in boundary_nodes.iter().enumerate() {
        if b {
            let p = m.nodes[i];
            assert!(
                p[0].abs() == w2 || p[1].abs() == l2,
                "boundary node {i} {p:?} not on the rectangle"
            );
        }
    }
    // Corners present.
    for c in [[-w2, -l2], [w2, -l2], [-w2, l2], [w2, l2]] {
        assert!(m.nodes.contains(&c), "corner {c:?} missing");
    }
    // Clamps: non-empty, sorted, two rows at the right end.
    for (set, y_end) in [(&m.clamp_bottom, -l2), (&m.clamp_top, l2)] {
        assert!(!set.is_empty());
        assert!(set.windows(2).all(|w| w[0] < w[1]));
        let mut ys: Vec<f64> = set.iter().map(|&i| m.nodes[i][1]).collect();
        ys.sort_by(f64::total_cmp);
        ys.dedup();
        assert_eq!(ys.len(), 2, "clamp rows at {ys:?}");
        let inner = if y_end < 0.0 { ys[1] } else { ys[0] };
        let dist = (inner - y_end).abs();
        assert!(ys.contains(&y_end));
        assert!(
            (dist / (m.spacing * 3f64.sqrt() / 2.0) - 1.0).abs() < 0.3,
            "clamp row gap {dist} vs spacing {}",
            m.spacing
        );
        // Each row spans the full width.
        for y in ys {
            let xs: Vec<f64> = set
                .iter()
                .map(|&i| m.nodes[i])
                .filter(|p| p[1] == y)
                .map(|p| p[0])
                .collect();
            assert!(xs.contains(&-w2) && xs.contains(&w2));
        }
    }
    let clamped = m.is_clamped();
    assert_eq!(
        clamped.iter().filter(|&&c| c).count(),
        m.clamp_bottom.len() + m.clamp_top.len()
    );
}

#[test]
fn invariants_hold_for_all_kinds() {
    for s in all_specs() {
        let m = Mesh::generate(&s).unwrap_or_else(|e| panic!("{s:?}: {e}"));
        check(&m);
    }
}

#[test]
fn deterministic_and_seed_dependent() {
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for mirror in [false, true] {
            let s = spec(kind, 2000, 1.0, 6.0, 42, mirror);
            let a = Mesh::generate(&s).unwrap();
            let b = Mesh::generate(&s).unwrap();
            assert_eq!(a.nodes, b.nodes);
            assert_eq!(a.triangles, b.triangles);
            assert_eq!(a.edges, b.edges);
            assert_eq!(a.hinges, b.hinges);
            assert_eq!(a.clamp_bottom, b.clamp_bottom);
            assert_eq!(a.clamp_top, b.clamp_top);
            let c = Mesh::generate(&MeshSpec { seed: 43, ..s }).unwrap();
            if kind == MeshKind::Random {
                assert_ne!(a.nodes, c.nodes);
            } else {
                assert_eq!(a.nodes, c.nodes);
            }
        }
    }
}

#[test]
fn node_count_near_target() {
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for mirror in [false, true] {
            for (target, l) in [(2000, 4.0), (2000, 18.0), (11250, 18.0)] {
                for seed in [1, 2] {
                    let m = Mesh::generate(&spec(kind, target, 1.0, l, seed, mirror)).unwrap();
                    let err = m.nodes.len() as f64 / target as f64 - 1.0;
                    assert!(
                        err.abs() < 0.05,
                        "{kind} mirror={mirror} target {target} L={l}: {} nodes",
                        m.nodes.len()
                    );
                }
            }
        }
    }
}

#[test]
fn mirror_symmetry_is_exact() {
    let cases = [
        spec(MeshKind::Random, 2000, 1.0, 4.0, 5, true),
        spec(MeshKind::Random, 11250, 1.0, 18.0, 9, true),
        spec(MeshKind::Structured, 2000, 1.0, 4.0, 0, false),
    ];
    for s in cases {
        let m = Mesh::generate(&s).unwrap();
        let map = m.mirror_map().expect("every node has a mirror node");
        for (i, &j) in map.iter().enumerate() {
            assert_eq!(map[j], i);
            assert_eq!(m.nodes[j][0], -m.nodes[i][0]);
            assert_eq!(m.nodes[j][1], m.nodes[i][1]);
        }
        let key = |t: &[usize; 3]| {
            let mut t = *t;
            t.sort();
            t
        };
        let tris: std::collections::BTreeSet<[usize; 3]> = m.triangles.iter().map(key).collect();
        for t in &m.triangles {
            assert!(
                tris.contains(&key(&t.map(|i| map[i]))),
                "{t:?} has no mirror"
            );
        }
        let cb = m
            .clamp_bottom
            .iter()
            .map(|&i| map[i])
            .collect::<std::collections::BTreeSet<_>>();
        assert_eq!(cb.into_iter().collect::<Vec<_>>(), m.clamp_bottom);
    }
    // A plain random mesh is not symmetric.
    let m = Mesh::generate(&spec(MeshKind::Random, 2000, 1.0, 4.0, 5, false)).unwrap();
    assert!(m.mirror_map().is_none());
}

#[test]
fn quality_figures() {
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for mirror in [false, true] {
            let s = spec(kind, 11250, 1.0, 18.0, 1, mirror);
            let t0 = std::time::Instant::now();
            let m = Mesh::generate(&s).unwrap();
            let dt = t0.elapsed();
            let q = m.quality();
            println!(
                "{kind:>10} mirror={mirror:<5} {:6} nodes {:6} tris  min angle {:5.2}  mean min {:5.2}  max {:6.2}  edge cv {:.4}  edge [{:.4}, {:.4}] mean {:.4}  spacing {:.4}  area {:.12}  {:.1} ms",
                q.nodes,
                q.triangles,
                q.min_angle_deg,
                q.mean_min_angle_deg,
                q.max_angle_deg,
                q.edge_cv,
                q.edge_min,
                q.edge_max,
                q.edge_mean,
                m.spacing,
                q.total_area,
                dt.as_secs_f64() * 1e3
            );
            assert_eq!(q.nodes, m.nodes.len());
            assert_eq!(q.hinges, m.hinges.len());
            assert!((q.total_area - 18.0).abs() < 1e-9 * 18.0);
            match kind {
                MeshKind::Structured => assert!(q.min_angle_deg > 25.0, "{q:?}"),
                MeshKind::Random => assert!(q.min_angle_deg > 20.0, "{q:?}"),
            }
        }
    }
}

#[test]
fn invalid_specs_are_rejected() {
    let good = spec(MeshKind::Random, 100, 1.0, 3.0, 0, false);
    assert!(Mesh::generate(&good).is_ok());
    for bad in [
        MeshSpec {
            width: 0.0,
            ..good.clone()
        },
        MeshSpec {
            width: f64::NAN,
            ..good.clone()
        },
        MeshSpec {
            length: f64::INFINITY,
            ..good.clone()
        },
        MeshSpec {
            length: -1.0,
            ..good.clone()
        },
        MeshSpec {
            length: 1.0,
            ..good.clone()
        },
        MeshSpec {
            target_nodes: 49,
            ..good.clone()
        },
    ] {
        let e = Mesh::generate(&bad).unwrap_err();
        assert!(matches!(e, MeshError::InvalidSpec(_)), "{e}");
        assert!(!e.to_string().is_empty());
    }
}

#[test]
fn mesh_kind_round_trips() {
    for k in [MeshKind::Random, MeshKind::Structured] {
        assert_eq!(k.to_string().parse::<MeshKind>().unwrap(), k);
    }
    assert!("hex".parse::<MeshKind>().is_err());
}

#[test]
fn random_interior_nodes_keep_off_the_rows() {
    for mirror in [false, true] {
        let m = Mesh::generate(&spec(MeshKind::Random, 3000, 1.0, 6.0, 11, mirror)).unwrap();
        let (w2, l2) = (m.width / 2.0, m.length / 2.0);
        let clamped = m.is_clamped();
        let row_y = |set: &[usize]| {
            set.iter()
                .map(|&i| m.nodes[i][1])
                .find(|y| y.abs() != l2)
                .unwrap()
        };
        let (yb, yt) = (row_y(&m.clamp_bottom), row_y(&m.clamp_top));
        let mut n_free = 0;
        for (i, p) in m.nodes.iter().enumerate() {
            let on_column = p[0].abs() == w2 || (mirror && p[0] == 0.0);
            if clamped[i] || on_column {
                continue;
            }
            n_free += 1;
            let d = (w2 - p[0].abs()).min(p[1] - yb).min(yt - p[1]);
            assert!(d >= 0.5 * m.spacing, "node {i} {p:?} at {d} from a row");
            if mirror {
                assert!(p[0].abs() >= 0.5 * m.spacing);
            }
        }
        assert!(n_free > 2000);
    }
}

#[test]
fn random_quality_over_seeds() {
    // Measured over seeds 0..20: worst min angle 25.1-27.4 degrees, edge cv
    // 0.195-0.200, node counts within 1.5% (targets 500..11250).
    for mirror in [false, true] {
        for seed in 0..6 {
            let m = Mesh::generate(&spec(MeshKind::Random, 2000, 1.0, 18.0, seed, mirror)).unwrap();
            let q = m.quality();
            assert!(q.min_angle_deg > 20.0, "seed {seed}: {q:?}");
            assert!(q.edge_cv < 0.25, "seed {seed}: {q:?}");
            assert!(
                (q.nodes as f64 / 2000.0 - 1.0).abs() < 0.03,
                "seed {seed}: {q:?}"
            );
        }
    }
}

#[test]
fn jitter_lowers_the_min_angle_deterministically_by_seed() {
    let mesh = Mesh::generate(&spec(MeshKind::Structured, 800, 1.0, 6.0, 1, true)).unwrap();
    let base = mesh.quality().min_angle_deg;
    let a = mesh.jittered(0.3, 5).unwrap();
    let b = mesh.jittered(0.3, 5).unwrap();
    let c = mesh.jittered(0.3, 6).unwrap();
    assert_eq!(a.nodes, b.nodes, "same seed, same mesh");
    assert_ne!(a.nodes, c.nodes, "another seed, another mesh");
    let (qa, qc) = (a.quality(), c.quality());
    assert!(
        qa.min_angle_deg < base - 10.0 && qc.min_angle_deg < base - 10.0,
        "{base} -> {} / {}",
        qa.min_angle_deg,
        qc.min_angle_deg
    );
    // Larger jitter, worse angles; zero jitter, the mesh itself.
    let worse = mesh.jittered(0.4, 5).unwrap().quality().min_angle_deg;
    let milder = mesh.jittered(0.1, 5).unwrap().quality().min_angle_deg;
    assert!(worse < qa.min_angle_deg && qa.min_angle_deg < milder && milder < base);
    assert_eq!(mesh.jittered(0.0, 5).unwrap().nodes, mesh.nodes);
    // Area, clamps, edges, mirror symmetry and the edge lines are kept.
    assert!((qa.total_area - mesh.quality().total_area).abs() < 1e-9);
    assert!(a.mirror_map().is_some());
    for &i in mesh.clamp_bottom.iter().chain(&mesh.clamp_top) {
        assert_eq!(a.nodes[i], mesh.nodes[i]);
    }
    for (p, q) in mesh.nodes.iter().zip(&a.nodes) {
        if (p[0].abs() - 0.5).abs() < 1e-12 {
            assert_eq!(p[0], q[0], "edge node left its line");
        }
    }
}
