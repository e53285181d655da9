//! The clamped, tensioned, twisted ribbon as a `Model`.
//!
//! Scaled units: lengths in `W`, forces in `E h W` (so the 2D modulus is 1).
//! Each rod grips the clamp strip of its end (see `mesh`): gripped nodes
//! turn rigidly by `+-theta/2` about the long axis and move along `y` with
//! their rod. Rigid translation along `y` is removed by moving the rods
//! symmetrically: the single rod unknown `u` is the end-to-end extension,
//! the top rod moves by `+u/2` and the bottom rod by `-u/2`, and the
//! tension `F = T` (scaled) does work `F u`.

use nalgebra::Vector3;

use super::assembly::{
    CstElement, Dof, Elements, HingeElement, Kinematics, Model, ShellElement, SpringElement,
};
use super::cst::{PlaneStress, TriangleRest};
use super::shell::ShellRest;
use super::symmetry::Reflection;
use super::{hinge, spring, BendModel, StretchModel};
use crate::mesh::Mesh;

/// Constants of the elastic model in scaled units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Elasticity {
    /// Poisson's ratio of the continuum (CST law and stress measurement).
    pub poisson: f64,
    /// Bending modulus `(h/W)^2 / (12 (1 - nu^2))`.
    pub bending_modulus: f64,
    /// Multiplier on Van Gelder spring stiffnesses (1 = uncalibrated).
    pub spring_scale: f64,
    /// Hinge calibration constant `c` in `k = c B |e|^2 / (A_1 + A_2)`.
    pub hinge_calibration: f64,
    /// Hinges or shell elements.
    pub bending: BendModel,
}

/// Which ends are gripped and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grip {
    /// Clamped rods: fixed across the width and out of plane, free along `y` with the rod.
    Clamped,
    /// Rollers for calibration: only `y` follows the rod; `x` free (one node pinned), `z` held flat.
    Rollers,
}

/// Build a model of the mesh with a stretching model, hinges and rods at both ends.
pub fn build(
    mesh: &Mesh,
    stretch: StretchModel,
    el: &Elasticity,
    grip: Grip,
    tension: f64,
    planar: bool,
) -> Model {
    let (kinematics, rod) = kinematics(mesh, grip, planar);
    let elements = Elements {
        springs: match stretch {
            StretchModel::Springs => spring_elements(mesh, el),
            StretchModel::Cst => Vec::new(),
        },
        triangles: match stretch {
            StretchModel::Cst => cst_elements(mesh),
            StretchModel::Springs => Vec::new(),
        },
        material: PlaneStress::new(1.0, el.poisson),
        hinges: match el.bending {
            BendModel::Hinge => hinge_elements(mesh, el),
            BendModel::Shell => Vec::new(),
        },
        shells: match el.bending {
            BendModel::Shell => shell_elements(mesh, el),
            BendModel::Hinge => Vec::new(),
        },
    };
    Model::new(kinematics, elements, vec![(rod, tension)])
}

/// The unknowns of each node under `grip` (`planar`: no out-of-plane
/// ones), the rods' displacement last; returns it with the rod's unknown.
fn kinematics(mesh: &Mesh, grip: Grip, planar: bool) -> (Kinematics, usize) {
    let n = mesh.nodes.len();
    let clamped = mesh.is_clamped();
    let mut top = vec![false; n];
    for &i in &mesh.clamp_top {
        top[i] = true;
    }
    let mut dofs = Vec::with_capacity(n);
    let mut next = 0;
    let free = |next: &mut usize| {
        let d = Dof::Free(*next);
        *next += 1;
        d
    };
    // Node whose x is pinned under rollers: the one closest to the centre.
    let pin = (0..n)
        .min_by(|&a, &b| {
            let ra = mesh.nodes[a][0].powi(2) + mesh.nodes[a][1].powi(2);
            let rb = mesh.nodes[b][0].powi(2) + mesh.nodes[b][1].powi(2);
            ra.total_cmp(&rb)
        })
        .unwrap_or(0);
    let mut rod_nodes = Vec::new();
    for i in 0..n {
        let z = |next: &mut usize| if planar { Dof::Fixed } else { free(next) };
        if clamped[i] {
            rod_nodes.push(i);
            let x = match grip {
                Grip::Clamped => Dof::Fixed,
                Grip::Rollers => free(&mut next),
            };
            let zd = match grip {
                Grip::Clamped => Dof::Fixed,
                Grip::Rollers => z(&mut next),
            };
            dofs.push([x, Dof::Fixed, zd]);
        } else {
            let x = if grip == Grip::Rollers && i == pin {
                Dof::Fixed
            } else {
                free(&mut next)
            };
            let y = free(&mut next);
            dofs.push([x, y, z(&mut next)]);
        }
    }
    let rod = next;
    for &i in &rod_nodes {
        dofs[i][1] = Dof::Rod {
            index: rod,
            weight: if top[i] { 0.5 } else { -0.5 },
        };
    }
    let base = mesh
        .nodes
        .iter()
        .map(|p| Vector3::new(p[0], p[1], 0.0))
        .collect();
    let kinematics = Kinematics {
        dofs,
        n_unknowns: next + 1,
        base,
    };
    (kinematics, rod)
}

/// Distance between two nodes of the flat mesh.
fn rest_distance(mesh: &Mesh, a: usize, b: usize) -> f64 {
    let (p, q) = (mesh.nodes[a], mesh.nodes[b]);
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// One spring per edge, with Van Gelder's stiffness from the edge's
/// length and the area of its triangles.
fn spring_elements(mesh: &Mesh, el: &Elasticity) -> Vec<SpringElement> {
    let areas: Vec<f64> = (0..mesh.triangles.len())
        .map(|t| mesh.triangle_area(t))
        .collect();
    let edge_area = |e: usize| -> f64 {
        mesh.edge_triangles[e]
            .iter()
            .flatten()
            .map(|&t| areas[t])
            .sum()
    };
    mesh.edges
        .iter()
        .enumerate()
        .map(|(e, &[a, b])| {
            let rest = rest_distance(mesh, a, b);
            SpringElement {
                nodes: [a, b],
                rest,
                k: el.spring_scale * spring::van_gelder_stiffness(1.0, edge_area(e), rest),
            }
        })
        .collect()
}

/// One constant-strain triangle per mesh triangle.
fn cst_elements(mesh: &Mesh) -> Vec<CstElement> {
    mesh.triangles
        .iter()
        .map(|&t| CstElement {
            nodes: t,
            rest: TriangleRest::new([mesh.nodes[t[0]], mesh.nodes[t[1]], mesh.nodes[t[2]]]),
        })
        .collect()
}

/// One hinge per interior edge; stiffness from the rest edge length and
/// the two adjacent triangle areas.
pub(crate) fn hinge_elements(mesh: &Mesh, el: &Elasticity) -> Vec<HingeElement> {
    let tri_area = |a: usize, b: usize, c: usize| {
        let (p, q, r) = (mesh.nodes[a], mesh.nodes[b], mesh.nodes[c]);
        0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1])).abs()
    };
    mesh.hinges
        .iter()
        .map(|h| {
            let [a, b] = h.edge;
            let [c, d] = h.wings;
            let area_sum = tri_area(a, b, c) + tri_area(b, a, d);
            HingeElement {
                nodes: [a, b, c, d],
                k: hinge::stiffness(
                    el.hinge_calibration,
                    el.bending_modulus,
                    rest_distance(mesh, a, b),
                    area_sum,
                ),
            }
        })
        .collect()
}

/// One shell element per triangle, with the far node of the
/// neighbour across each edge (the triangle's own opposite corner where
/// the edge is on the boundary).
pub(crate) fn shell_elements(mesh: &Mesh, el: &Elasticity) -> Vec<ShellElement> {
    mesh.triangles
        .iter()
        .enumerate()
        .map(|(t, &v)| {
            let mut nodes = [v[0], v[1], v[2], v[0], v[1], v[2]];
            let mut far = [None; 3];
            for i in 0..3 {
                let (a, b) = (v[(i + 1) % 3], v[(i + 2) % 3]);
                if let Some(o) = far_node(mesh, t, a, b) {
                    nodes[3 + i] = o;
                    far[i] = Some(mesh.nodes[o]);
                }
            }
            let corners = v.map(|n| mesh.nodes[n]);
            ShellElement {
                nodes,
                rest: ShellRest::new(corners, far, el.bending_modulus, el.poisson),
            }
        })
        .collect()
}

/// The node opposite edge `a b` in the other triangle holding it, if any.
fn far_node(mesh: &Mesh, t: usize, a: usize, b: usize) -> Option<usize> {
    let key = [a.min(b), a.max(b)];
    let e = mesh.edges.binary_search(&key).ok()?;
    let other = mesh.edge_triangles[e].iter().flatten().find(|&&o| o != t)?;
    mesh.triangles[*other]
        .iter()
        .copied()
        .find(|&n| n != a && n != b)
}

/// Free length between the rods: from the innermost gripped node of the
/// bottom clamp to the innermost gripped node of the top clamp.
pub fn free_length(mesh: &Mesh) -> f64 {
    let (bottom, top) = free_span(mesh);
    top - bottom
}

/// The `y` of the innermost gripped nodes of the bottom and the top clamp:
/// the ends of the free length.
pub fn free_span(mesh: &Mesh) -> (f64, f64) {
    let top = mesh
        .clamp_top
        .iter()
        .map(|&i| mesh.nodes[i][1])
        .fold(f64::INFINITY, f64::min);
    let bottom = mesh
        .clamp_bottom
        .iter()
        .map(|&i| mesh.nodes[i][1])
        .fold(f64::NEG_INFINITY, f64::max);
    (bottom, top)
}

/// The ribbon problem: model plus the bookkeeping of the twist.
#[derive(Debug, Clone)]
pub struct Ribbon {
    /// The mesh (scaled units, `W = 1`).
    pub mesh: Mesh,
    /// The model.
    pub model: Model,
    /// Index of the rod unknown (end-to-end extension).
    pub rod: usize,
    /// Tension `T`.
    pub tension: f64,
    /// Current total twist angle `theta`.
    pub theta: f64,
    /// Elastic constants.
    pub elasticity: Elasticity,
    /// Each node's mirror image under `x -> -x` (mirror-symmetric meshes).
    pub mirror: Option<Vec<usize>>,
}

impl Ribbon {
    /// A clamped ribbon at zero twist.
    pub fn new(mesh: Mesh, stretch: StretchModel, elasticity: Elasticity, tension: f64) -> Ribbon {
        let model = build(&mesh, stretch, &elasticity, Grip::Clamped, tension, false);
        let rod = model.n_unknowns - 1;
        let mirror = mesh.mirror_map();
        Ribbon {
            mesh,
            model,
            rod,
            tension,
            theta: 0.0,
            elasticity,
            mirror,
        }
    }

    /// Free length `L / W` between the clamps (the `L` of every dimensionless group).
    pub fn length(&self) -> f64 {
        free_length(&self.mesh)
    }

    /// Turn the rods to total twist `theta` (top `+theta/2`, bottom `-theta/2`).
    pub fn set_twist(&mut self, theta: f64) {
        self.theta = theta;
        for &i in self.mesh.clamp_top.iter() {
            let x = self.mesh.nodes[i][0];
            self.model.base[i] = Vector3::new(
                x * (0.5 * theta).cos(),
                self.mesh.nodes[i][1],
                x * (0.5 * theta).sin(),
            );
        }
        for &i in self.mesh.clamp_bottom.iter() {
            let x = self.mesh.nodes[i][0];
            self.model.base[i] = Vector3::new(
                x * (0.5 * theta).cos(),
                self.mesh.nodes[i][1],
                -x * (0.5 * theta).sin(),
            );
        }
    }

    /// The analytic helicoid at the current twist, as unknowns: the map
    /// `X = (x' cos(tau y), (1 + e0) y, x' sin(tau y))` with `tau = theta / L`,
    /// `e0 = T - eta^2 / 24` and the Poisson contraction `x' = x (1 - nu T)`.
    pub fn helicoid(&self) -> Vec<f64> {
        let l = self.length();
        let tau = self.theta / l;
        let e0 = self.tension - tau * tau / 24.0;
        let contract = 1.0 - self.elasticity.poisson * self.tension;
        let x: Vec<Vector3<f64>> = self
            .mesh
            .nodes
            .iter()
            .map(|p| {
                let xs = p[0] * contract;
                Vector3::new(
                    xs * (tau * p[1]).cos(),
                    (1.0 + e0) * p[1],
                    xs * (tau * p[1]).sin(),
                )
            })
            .collect();
        self.model
            .unknowns_from_positions(&x, &[(self.rod, e0 * l)])
    }

    /// Lumped mass per unknown: a third of each adjacent triangle's area per
    /// node coordinate; the rod unknown carries its gripped nodes' mass times
    /// the square of their weight (`1/4`). Areal density is 1 in scaled units.
    pub fn lumped_mass(&self) -> Vec<f64> {
        let mut node_mass = vec![0.0; self.mesh.nodes.len()];
        for (t, tri) in self.mesh.triangles.iter().enumerate() {
            let a = self.mesh.triangle_area(t) / 3.0;
            for &n in tri {
                node_mass[n] += a;
            }
        }
        let mut mass = vec![0.0; self.model.n_unknowns];
        for (n, d) in self.model.dofs.iter().enumerate() {
            for c in d {
                match *c {
                    super::assembly::Dof::Free(i) => mass[i] += node_mass[n],
                    super::assembly::Dof::Rod { index, weight } => {
                        mass[index] += node_mass[n] * weight * weight
                    }
                    super::assembly::Dof::Fixed => {}
                }
            }
        }
        mass
    }

    /// Out-of-helicoid deflection of every node. The helicoid is ruled by
    /// straight lines through the long axis; the line of each cross-section
    /// is fitted (principal direction of the section's nodes in the `x z`
    /// plane, in bins one spacing long in the reference `y`), which absorbs
    /// the small departures of the local twist rate from `theta / L` near
    /// the clamps; the deflection is the distance from that line along its
    /// normal. Wrinkles, even in `x`, do not turn the fitted line.
    pub fn deflection(&self, q: &[f64]) -> Vec<f64> {
        let x = self.model.positions(q);
        let y0 = -0.5 * self.mesh.length;
        let dy = self.mesh.spacing;
        let bins = ((self.mesh.length / dy).ceil() as usize).max(1);
        let bin = |y: f64| (((y - y0) / dy).floor().max(0.0) as usize).min(bins - 1);
        let (mut sxx, mut szz, mut sxz) = (vec![0.0; bins], vec![0.0; bins], vec![0.0; bins]);
        for (p, r) in x.iter().zip(&self.mesh.nodes) {
            let b = bin(r[1]);
            sxx[b] += p.x * p.x;
            szz[b] += p.z * p.z;
            sxz[b] += p.x * p.z;
        }
        let phi: Vec<f64> = (0..bins)
            .map(|b| 0.5 * (2.0 * sxz[b]).atan2(sxx[b] - szz[b]))
            .collect();
        x.iter()
            .zip(&self.mesh.nodes)
            .map(|(p, r)| {
                let f = phi[bin(r[1])];
                -p.x * f.sin() + p.z * f.cos()
            })
            .collect()
    }

    /// The symmetry-breaking part of the deflection, `(w(x) + w(-x)) / 2`.
    ///
    /// The helicoid branch is invariant under `x -> -x` combined with a half
    /// turn about the long axis, which maps a deflection `w(x)` to `-w(-x)`:
    /// its deflection is odd in `x` (cross-sections bow slightly, by ~1 h on
    /// coarse meshes). Longitudinal wrinkles are even. The even part is thus
    /// exactly zero on the helicoid branch and measures the wrinkles alone.
    /// Without a mirror map (non-mirrored meshes) the whole deflection is returned.
    pub fn wrinkle_deflection(&self, q: &[f64]) -> Vec<f64> {
        let w = self.deflection(q);
        match &self.mirror {
            Some(m) => (0..w.len()).map(|i| 0.5 * (w[i] + w[m[i]])).collect(),
            None => w,
        }
    }

    /// Normal component of a mode `v` (in unknowns) at the configuration `q`,
    /// against the ideal helicoid normal `(-sin phi, 0, cos phi)` with
    /// `phi = theta Y / L_c` (`L_c` the current free length).
    pub fn mode_deflection(&self, q: &[f64], v: &[f64]) -> Vec<f64> {
        let lc = self.length() + q[self.rod];
        let x = self.model.positions(q);
        self.model
            .dofs
            .iter()
            .zip(&x)
            .map(|(d, p)| {
                let comp = |c: usize| match d[c] {
                    super::assembly::Dof::Free(i) => v[i],
                    super::assembly::Dof::Rod { index, weight } => weight * v[index],
                    super::assembly::Dof::Fixed => 0.0,
                };
                let phi = self.theta * p.y / lc;
                -comp(0) * phi.sin() + comp(2) * phi.cos()
            })
            .collect()
    }

    /// The symmetry of the helicoid branch on a mirror-symmetric mesh: node
    /// `i` maps to its mirror `m(i)` with `(X, Y, Z) -> (-X, Y, -Z)` (the
    /// mirror `x -> -x` followed by a half turn about the long axis); the
    /// rod unknown maps to itself. `None` without a mirror map.
    pub fn symmetry(&self) -> Option<Reflection> {
        let mirror = self.mirror.as_ref()?;
        let n = self.model.n_unknowns;
        let mut partner: Vec<usize> = (0..n).collect();
        let mut sign = vec![1.0; n];
        for (a, d) in self.model.dofs.iter().enumerate() {
            let b = mirror[a];
            for (c, s) in [-1.0, 1.0, -1.0].into_iter().enumerate() {
                match (d[c], self.model.dofs[b][c]) {
                    (Dof::Free(i), Dof::Free(j)) => {
                        partner[i] = j;
                        sign[i] = s;
                    }
                    (Dof::Fixed, Dof::Fixed) | (Dof::Rod { .. }, Dof::Rod { .. }) => {}
                    _ => return None,
                }
            }
        }
        Some(Reflection::new(partner, sign))
    }

    /// `d/d(dtheta)` of [`Ribbon::rotate_by`] at `dtheta = 0`: how the
    /// unknowns move as every cross-section of `q` starts to turn, at
    /// `y / L` radians per radian (the rod unknown stays). The turning part
    /// of a branch tangent, which a predictor turns exactly instead.
    pub fn turning_rate(&self, q: &[f64]) -> Vec<f64> {
        let l = self.length();
        let v: Vec<Vector3<f64>> = self
            .model
            .positions(q)
            .iter()
            .map(|p| {
                let w = p.y / l;
                Vector3::new(-w * p.z, 0.0, w * p.x)
            })
            .collect();
        self.model.unknowns_from_positions(&v, &[(self.rod, 0.0)])
    }

    /// Predictor for a twist increment: turn every cross-section of the
    /// state `q` about the long axis by `dtheta * y / L`.
    pub fn rotate_by(&self, q: &[f64], dtheta: f64) -> Vec<f64> {
        let l = self.length();
        let x: Vec<Vector3<f64>> = self
            .model
            .positions(q)
            .iter()
            .map(|p| {
                let phi = dtheta * p.y / l;
                let (s, c) = phi.sin_cos();
                Vector3::new(c * p.x - s * p.z, p.y, s * p.x + c * p.z)
            })
            .collect();
        self.model
            .unknowns_from_positions(&x, &[(self.rod, q[self.rod])])
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BendModel, StretchModel};
    use crate::validate::derivatives::perturbed_ribbon;

    #[test]
    fn turning_rate_is_the_derivative_of_rotate_by() {
        let (ribbon, q) =
            perturbed_ribbon(600, StretchModel::Springs, BendModel::Hinge, 3).unwrap();
        let rate = ribbon.turning_rate(&q);
        // Central difference: error ~ eps^2 |x| / 6 ~ 1e-10 of the
        // positions (0.2 m), round-off ~ 1e-16 |x| / eps.
        let eps = 1e-4;
        let up = ribbon.rotate_by(&q, eps);
        let down = ribbon.rotate_by(&q, -eps);
        let scale = rate.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 1e-3, "the ribbon turns: {scale}");
        for (i, r) in rate.iter().enumerate() {
            let fd = (up[i] - down[i]) / (2.0 * eps);
            assert!((fd - r).abs() <= 1e-8 * scale, "unknown {i}: {r} vs {fd}");
        }
        assert_eq!(rate[ribbon.rod], 0.0);
    }
}
