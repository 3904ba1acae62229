//! Timing of the per-step bound kernels of a deforming 13 × 30 lattice (the paper plate's), the
//! ring-grid kernels against the segment-by-segment ones, best of `REPEATS` runs each, alternating:
//!
//!     RAYON_NUM_THREADS=1 cargo run --release -p vlm-core --example ring_grid_timing
//!
//! Prints ms per call for the influence matrix (390 collocation points × 823 edges) and the bound
//! velocity at the 823 edge midpoints (the loads), and the largest difference between the two.

use std::time::Instant;
use vlm_core::biot_savart::{default_path, induced_velocities, Core, SegmentSet};
use vlm_core::influence::{bound_edges, influence_matrix_rows};
use vlm_core::ring_grid::RingGrid;
use vlm_core::Lattice;

const REPEATS: usize = 40;

fn best(mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn main() {
    let (m, n) = (13, 30);
    let a = 0.83;
    let mut corners = Vec::new();
    for i in 0..=m {
        for j in 0..=n {
            let (x, y) = (a * i as f64 / m as f64, a * j as f64 / n as f64);
            corners.push([x, y, 0.01 * (y / a).powi(2) * (1.0 + 0.5 * (x - 0.4))]);
        }
    }
    let lat = Lattice::new(m, n, &corners).unwrap();
    let core = Core::CutOff {
        radius: 1e-6 * a / m as f64,
    };
    let edges = bound_edges(&lat, None);
    let mids: Vec<[f64; 3]> = edges
        .iter()
        .map(|e| std::array::from_fn(|d| 0.5 * (e.a[d] + e.b[d])))
        .collect();
    let strengths: Vec<f64> = (0..edges.len()).map(|k| (0.3 * k as f64).sin()).collect();
    let path = default_path();
    let (mut t_old_a, mut t_new_a, mut t_old_v, mut t_new_v) =
        (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
    let (mut da, mut dv) = (0.0f64, 0.0f64);
    for _ in 0..REPEATS {
        let mut old = Vec::new();
        t_old_a = t_old_a.min(best(|| {
            old = vlm_core::influence::edge_assembly(path, &lat, &edges, core, false)
        }));
        let mut new = Vec::new();
        t_new_a = t_new_a.min(best(|| {
            new = influence_matrix_rows(&lat, &edges, core, false)
        }));
        da = old
            .iter()
            .zip(&new)
            .fold(da, |d, (x, y)| d.max((x - y).abs()));
        let mut set = SegmentSet::new();
        let mut vo = vec![[0.0; 3]; mids.len()];
        t_old_v = t_old_v.min(best(|| {
            set.clear();
            // The loads' chain order: spanwise rows, then the chordwise edges column by column.
            let spanwise = (m + 1) * n;
            for k in (0..spanwise)
                .chain((0..=n).flat_map(|j| (0..m).map(move |i| spanwise + i * (n + 1) + j)))
            {
                set.push(edges[k].a, edges[k].b, strengths[k], core);
            }
            induced_velocities(&mids, &set, &mut vo)
        }));
        let mut vn = vec![[0.0; 3]; mids.len()];
        t_new_v = t_new_v.min(best(|| {
            RingGrid::new(&lat, core).induced_velocities(path, &strengths, &mids, false, &mut vn)
        }));
        for (x, y) in vo.iter().zip(&vn) {
            for d in 0..3 {
                dv = dv.max((x[d] - y[d]).abs());
            }
        }
    }
    println!(
        "{path}: influence {:.3} ms -> {:.3} ms ({:.2}x), |dA| {da:.1e}; bound velocity {:.3} ms -> {:.3} ms ({:.2}x), |du| {dv:.1e}",
        1e3 * t_old_a,
        1e3 * t_new_a,
        t_old_a / t_new_a,
        1e3 * t_old_v,
        1e3 * t_new_v,
        t_old_v / t_new_v
    );
}
