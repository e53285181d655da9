//! Mesh quality figures.

use serde::Serialize;

use super::Mesh;

/// Summary figures of a mesh: counts, triangle angles, edge lengths, area.
#[derive(Debug, Clone, Serialize)]
pub struct MeshQuality {
    pub nodes: usize,
    pub triangles: usize,
    pub edges: usize,
    pub hinges: usize,
    /// Smallest triangle angle over the mesh (degrees).
    pub min_angle_deg: f64,
    /// Mean over triangles of each triangle's smallest angle (degrees).
    pub mean_min_angle_deg: f64,
    /// Largest triangle angle over the mesh (degrees).
    pub max_angle_deg: f64,
    pub edge_min: f64,
    pub edge_max: f64,
    pub edge_mean: f64,
    /// Coefficient of variation of edge lengths: (population) std / mean.
    pub edge_cv: f64,
    /// Sum of triangle areas.
    pub total_area: f64,
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Angle at the origin between `u` and `v`, via atan2 (robust near 0 and pi).
fn angle(u: [f64; 2], v: [f64; 2]) -> f64 {
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    cross.abs().atan2(dot)
}

pub(crate) fn compute(mesh: &Mesh) -> MeshQuality {
    let (mut amin, mut amax, mut asum) = (f64::INFINITY, 0.0f64, 0.0);
    let mut area = 0.0;
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let p = tri.map(|i| mesh.nodes[i]);
        let mut tmin = f64::INFINITY;
        for k in 0..3 {
            let a = angle(sub(p[(k + 1) % 3], p[k]), sub(p[(k + 2) % 3], p[k]));
            tmin = tmin.min(a);
            amax = amax.max(a);
        }
        amin = amin.min(tmin);
        asum += tmin;
        area += mesh.triangle_area(t);
    }
    let lens: Vec<f64> = mesh
        .edges
        .iter()
        .map(|e| {
            let d = sub(mesh.nodes[e[0]], mesh.nodes[e[1]]);
            d[0].hypot(d[1])
        })
        .collect();
    let ne = lens.len().max(1) as f64;
    let mean = lens.iter().sum::<f64>() / ne;
    let var = lens.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / ne;
    let nt = mesh.triangles.len().max(1) as f64;
    MeshQuality {
        nodes: mesh.nodes.len(),
        triangles: mesh.triangles.len(),
        edges: mesh.edges.len(),
        hinges: mesh.hinges.len(),
        min_angle_deg: amin.to_degrees(),
        mean_min_angle_deg: (asum / nt).to_degrees(),
        max_angle_deg: amax.to_degrees(),
        edge_min: lens.iter().copied().fold(f64::INFINITY, f64::min),
        edge_max: lens.iter().copied().fold(0.0, f64::max),
        edge_mean: mean,
        edge_cv: var.sqrt() / mean,
        total_area: area,
    }
}
