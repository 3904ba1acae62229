#!/usr/bin/env bash
# The aarch64 NEON kernels' tests, cross-built here and run under qemu user-mode emulation.
#
#   bash tools/test_neon_qemu.sh            # from anywhere in the checkout
#   NEON_QEMU_TIME=1 bash tools/test_neon_qemu.sh   # also the kernel_cpu example, NEON vs portable
#
# Issue 11 asks that the tests compare every kernel path a machine has against the portable
# build; no machine here is an aarch64 one, so this script builds the kernel crates for
# aarch64-unknown-linux-gnu and runs their tests under `qemu-aarch64` (which reports NEON), once
# with COROFSI_KERNELS=neon and once with COROFSI_KERNELS=portable:
#
# 1. cargo test --release -p kernel-dispatch -p vlm-core   (the lane kernels of biot_savart.rs run
#    under pulp's aarch64 `Neon`; every_available_path_* compare them with the portable build)
# 2. cargo test --release -p coro-core --lib corotation    (on aarch64 NEON is the baseline, so the
#    element kernels' NEON build is the portable one; this checks that it compiles and passes)
#
# Needs the Rust target aarch64-unknown-linux-gnu, the cross linker aarch64-linux-gnu-gcc, the
# aarch64 sysroot /usr/aarch64-linux-gnu and qemu-aarch64; where one is missing it prints
# "skipped: <why>" and exits 0 (CI calls it on machines that may lack them). Release builds,
# because the emulated debug build is far slower; its own target directory (target-aarch64, or
# NEON_TARGET_DIR) so that it never invalidates the host build. Measured on a shared 2-core AMD
# EPYC: ≈ 9 min for a first build, 3 min (load 2) to 12 min (load 7) per COROFSI_KERNELS value
# (vlm-core's linear and unsteady tests dominate). Timings under emulation say nothing about an aarch64 CPU's speed:
# NEON_QEMU_TIME prints them only as a sanity ratio.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

target=aarch64-unknown-linux-gnu
linker=aarch64-linux-gnu-gcc
sysroot=/usr/aarch64-linux-gnu
target_dir="${NEON_TARGET_DIR:-target-aarch64}"

skip() {
    printf 'test_neon_qemu: skipped: %s\n' "$*"
    exit 0
}

command -v cargo >/dev/null 2>&1 || skip "no cargo on PATH"
[ -d "$(rustc --print sysroot)/lib/rustlib/$target" ] ||
    skip "Rust target $target not installed (rustup target add $target)"
command -v "$linker" >/dev/null 2>&1 || skip "no cross linker $linker (gcc-aarch64-linux-gnu)"
command -v qemu-aarch64 >/dev/null 2>&1 || skip "no qemu-aarch64 (qemu-user)"
[ -d "$sysroot" ] || skip "no aarch64 sysroot at $sysroot (libc6-dev-arm64-cross)"

export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER="$linker"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L $sysroot"
cross=(--release --target "$target" --target-dir "$target_dir")

step() { printf '\n==> %s\n' "$*"; }

step "build the kernel crates' tests for $target (release, $target_dir)"
cargo test "${cross[@]}" -p kernel-dispatch -p vlm-core -p coro-core --no-run

for k in neon portable; do
    step "COROFSI_KERNELS=$k under qemu-aarch64: kernel-dispatch, vlm-core"
    COROFSI_KERNELS=$k cargo test "${cross[@]}" -p kernel-dispatch -p vlm-core
    step "COROFSI_KERNELS=$k under qemu-aarch64: coro-core corotation"
    COROFSI_KERNELS=$k cargo test "${cross[@]}" -p coro-core --lib corotation
done

if [ -n "${NEON_QEMU_TIME:-}" ]; then
    step "kernel_cpu under qemu-aarch64 (EMULATED: a sanity ratio, not a performance figure)"
    cargo build "${cross[@]}" -p vlm-core --example kernel_cpu
    ex="$target_dir/$target/release/examples/kernel_cpu"
    for k in neon portable; do
        COROFSI_KERNELS=$k qemu-aarch64 -L "$sysroot" "$ex"
        COROFSI_KERNELS=$k qemu-aarch64 -L "$sysroot" "$ex" chain
    done
fi

step "NEON tests passed under qemu-aarch64"
