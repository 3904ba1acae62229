//! One-thread CPU time of `InfluenceSolver::solve_in_place` on a 390-unknown dense system (the
//! paper plate's 13 x 30 lattice), best of 200 batches of 50 solves.
use std::time::Instant;
use vlm_core::influence::InfluenceSolver;

fn main() {
    let n = 390;
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| {
        let x = ((i * 31 + j * 17) % 97) as f64 / 97.0 - 0.5;
        if i == j {
            x + n as f64 * 0.1
        } else {
            x
        }
    });
    let s = InfluenceSolver::new(&a).unwrap();
    let mut b: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin()).collect();
    let mut best = f64::MAX;
    for _ in 0..200 {
        let t = Instant::now();
        for _ in 0..50 {
            s.solve_in_place(&mut b).unwrap();
            let m = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            b.iter_mut().for_each(|v| *v /= m);
        }
        best = best.min(t.elapsed().as_secs_f64() / 50.0);
    }
    println!(
        "solve_in_place n = {n}: {:.1} us (checksum {:.6})",
        1e6 * best,
        b.iter().sum::<f64>()
    );
}
