//! CPU time of the summed Biot–Savart kernel on ONE thread, robust to other jobs on a shared
//! machine (the thread's own run time from /proc/thread-self/schedstat, best of 15):
//! `cargo run --release -p vlm-core --example kernel_cpu [chain]`.
//!
//! 1024 targets × 8192 segments, cut-off core; with `chain` the segments form chains of 400 (a
//! wake column's layout, where each segment's |r1| is the previous |r2|), otherwise each segment
//! stands alone (two roots per pair). Runs the build `COROFSI_KERNELS` selects (default: the
//! widest this CPU has). Prints G pairs per CPU-second and the cycles per lane vector that
//! implies at 3 GHz (4 lanes for AVX2, 2 for NEON, 8 for AVX-512's zmm).

use vlm_core::biot_savart::{default_path, induced_velocities_with, Core, KernelPath, SegmentSet};

/// This thread's CPU time in seconds (Linux; 0 elsewhere).
fn thread_cpu() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}

fn main() {
    let chained = std::env::args().nth(1).is_some_and(|a| a == "chain");
    let mut s = 7u64;
    let mut r = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let (nt, ns) = (1024, 8192);
    let targets: Vec<[f64; 3]> = (0..nt).map(|_| [r(), r(), r()]).collect();
    let mut set = SegmentSet::with_capacity(ns);
    let mut a = [0.0; 3];
    for k in 0..ns {
        if !chained || k % 400 == 0 {
            a = [r() * 4.0, r(), r() * 0.1];
        }
        let b = [a[0] + 0.1, a[1] + 0.05 * r(), a[2]];
        set.push(a, b, r(), Core::CutOff { radius: 1e-8 });
        a = b;
    }
    let path: KernelPath = default_path();
    let lanes = match path {
        KernelPath::Avx512 => 8.0,
        KernelPath::Avx2 => 4.0,
        KernelPath::Neon => 2.0,
        _ => 1.0,
    };
    let mut out = vec![[0.0; 3]; nt];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("one-thread pool");
    pool.install(|| {
        let mut best = f64::INFINITY;
        for _ in 0..15 {
            let c0 = thread_cpu();
            induced_velocities_with(path, &targets, &set, &mut out);
            best = best.min(thread_cpu() - c0);
        }
        let rate = (nt * ns) as f64 / best / 1e9;
        println!(
            "{path} {} segments ({} chained), one thread: {rate:.3} G pairs per CPU-second, {:.1} cycles per lane vector at 3 GHz",
            set.len(),
            set.chained(),
            3.0 / rate * lanes
        );
    });
}
