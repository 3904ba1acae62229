#!/usr/bin/env bash
# The AVX-512 kernels' tests on a machine without AVX-512, in Bochs's emulated Skylake-X.
#
#   bash tools/build_bochs_avx512.sh ~/src/Bochs/bochs      # once: a fixed Bochs 3.0 (see there)
#   bash tools/test_avx512_bochs.sh                          # BOCHS=target-bochs/bochs by default
#
# Issue 11 asks that the tests run every kernel path against the portable build. The AVX2 and
# portable paths run natively here, NEON under qemu-aarch64 (tools/test_neon_qemu.sh); QEMU's
# TCG cannot execute AVX-512, but Bochs can: its `corei7_skylake_x` model has AVX-512 F, CD, BW,
# DQ and VL, all that the `avx512` path (pulp's V4 and the hand-written kernels) needs. So:
#
# 1. build the unit tests of kernel-dispatch, vlm-core and coro-core (release, the host target:
#    the same run-time-dispatched code as the wheel);
# 2. pack them, their shared libraries and a static busybox into an initramfs, and a Linux kernel
#    and the initramfs into an ISO that isolinux boots;
# 3. boot it in Bochs (one emulated CPU, serial console to a file); the guest runs the three
#    crates' unit tests (vlm-core's narrowed by AVX512_VLM_FILTER where set) with
#    COROFSI_KERNELS=avx512 (the default path of every test; the `every_available_path_*` tests
#    compare it and the other paths with the portable build) and powers off;
# 4. fail unless the guest saw every feature of pulp's V4 and every suite ended with status 0.
#
# Needs: BOCHS (a Bochs from tools/build_bochs_avx512.sh; Debian's 2.7 cannot, see there) with
# BIOS-bochs-latest beside it or BOCHS_BIOS; a VGA BIOS (VGA_BIOS, default the vgabios package's);
# a Linux kernel image (VMLINUZ; default /boot/vmlinuz-*, else `apt-get download` of Debian's
# linux-image-amd64 kernel); a static busybox (busybox-static), isolinux.bin and ldlinux.c32
# (isolinux, syslinux-common), xorriso, cpio and gzip. Where one is missing it prints
# "skipped: <why>" and exits 0. Work files go to target-bochs/ (or AVX512_WORK_DIR).
#
# Measured on the shared 2-core AMD EPYC: ≈ 14 min in all (≈ 5 min with the kernel tests alone),
# 2.5 min of it the boot. Times inside the guest say nothing about an AVX-512 CPU's speed.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
root_dir=$(pwd)
work="${AVX512_WORK_DIR:-$root_dir/target-bochs}"
bochs="${BOCHS:-$work/bochs}"
bios="${BOCHS_BIOS:-$(dirname "$bochs")/BIOS-bochs-latest}"
vga_bios="${VGA_BIOS:-/usr/share/vgabios/vgabios.bin}"
timeout_s="${AVX512_BOCHS_TIMEOUT:-3600}"
# Every vlm-core test by default; AVX512_VLM_FILTER narrows them to a quicker set, e.g.
# "biot_savart:: ring_grid:: influence:: loads:: wake::" (the kernels alone; the unsteady and
# linear tests run the kernels inside whole solves, ≈ 10 min in emulation).
vlm_filter="${AVX512_VLM_FILTER-}"

skip() {
    printf 'test_avx512_bochs: skipped: %s\n' "$*"
    exit 0
}
step() { printf '\n==> %s\n' "$*"; }

command -v cargo >/dev/null 2>&1 || skip "no cargo on PATH"
[ -x "$bochs" ] || skip "no Bochs at $bochs (build one: tools/build_bochs_avx512.sh)"
[ -f "$bios" ] || skip "no Bochs BIOS at $bios (BOCHS_BIOS)"
[ -f "$vga_bios" ] || skip "no VGA BIOS at $vga_bios (VGA_BIOS; Debian package vgabios)"
for tool in xorriso cpio gzip python3 file ldd; do
    command -v "$tool" >/dev/null 2>&1 || skip "no $tool"
done
busybox=$(command -v busybox || true)
[ -n "$busybox" ] && file -L "$busybox" | grep -q 'statically linked' ||
    skip "no static busybox (busybox-static)"
isolinux=/usr/lib/ISOLINUX/isolinux.bin
ldlinux=/usr/lib/syslinux/modules/bios/ldlinux.c32
[ -f "$isolinux" ] && [ -f "$ldlinux" ] || skip "no isolinux.bin / ldlinux.c32 (isolinux, syslinux-common)"

mkdir -p "$work"
vmlinuz="${VMLINUZ:-}"
if [ -z "$vmlinuz" ]; then
    vmlinuz=$(ls /boot/vmlinuz-* 2>/dev/null | sort -V | tail -1 || true)
fi
if [ -z "$vmlinuz" ] || [ ! -r "$vmlinuz" ]; then
    vmlinuz=$(ls "$work"/kernel/boot/vmlinuz-* 2>/dev/null | sort -V | tail -1 || true)
fi
if [ -z "$vmlinuz" ]; then
    step "download a Debian kernel (apt-get download)"
    command -v apt-get >/dev/null 2>&1 && command -v dpkg-deb >/dev/null 2>&1 ||
        skip "no kernel image (VMLINUZ) and no apt-get / dpkg-deb to fetch Debian's"
    pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
    [ -n "$pkg" ] || skip "no kernel image (VMLINUZ) and no linux-image-amd64 in apt"
    (cd "$work" && apt-get download "$pkg" >/dev/null 2>&1) || skip "apt-get download $pkg failed"
    dpkg-deb -x "$work/$pkg"_*.deb "$work/kernel"
    vmlinuz=$(ls "$work"/kernel/boot/vmlinuz-* | sort -V | tail -1)
fi

step "build the kernel crates' unit tests (release, host target)"
tests=$(cargo test --release -p kernel-dispatch -p vlm-core -p coro-core --lib --no-run \
    --message-format=json 2>/dev/null | python3 -c '
import json, sys
for line in sys.stdin:
    try:
        j = json.loads(line)
    except ValueError:
        continue
    if j.get("reason") == "compiler-artifact" and j.get("executable") and j["profile"]["test"]:
        print(j["target"]["name"], j["executable"])
')
[ "$(printf '%s\n' "$tests" | grep -c .)" -eq 3 ] || { echo "expected three test binaries, got: $tests" >&2; exit 1; }

step "pack the guest (initramfs, ISO) in $work"
guest="$work/guest"
rm -rf "$guest" "$work/iso"
mkdir -p "$guest"/{bin,proc,sys,dev,t,tmp} "$work/iso/isolinux"
cp "$busybox" "$guest/bin/busybox"
names=()
while read -r name exe; do
    cp "$exe" "$guest/t/$name"
    strip "$guest/t/$name" 2>/dev/null || true
    names+=("$name")
    for lib in $(ldd "$exe" | grep -o '/[^ ]*'); do
        mkdir -p "$guest$(dirname "$lib")"
        cp -L "$lib" "$guest$lib"
    done
done <<< "$tests"
cat > "$guest/init" <<EOF
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
echo "=== cpu: \$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
echo "=== flags: \$(grep -m1 flags /proc/cpuinfo | tr ' ' '\n' | grep -E '^(sse4_2|popcnt|avx|avx2|bmi1|bmi2|abm|fma|avx512[a-z]*)\$' | tr '\n' ' ')"
cd /t
export RUST_TEST_THREADS=1 COROFSI_KERNELS=avx512
for suite in ${names[*]}; do
    filter=""
    [ "\$suite" = vlm_core ] && filter="$vlm_filter"
    echo "=== run \$suite \$filter"; ./\$suite -q \$filter; echo "=== status \$suite \$?"
done
echo "=== guest done"
sleep 5  # let the serial line drain before the power goes
poweroff -f
EOF
chmod +x "$guest/init"
(cd "$guest" && find . | cpio -o -H newc 2>/dev/null | gzip -1 > "$work/iso/initrd.gz")
cp "$vmlinuz" "$work/iso/vmlinuz"
cp "$isolinux" "$ldlinux" "$work/iso/isolinux/"
cat > "$work/iso/isolinux/isolinux.cfg" <<'EOF'
SERIAL 0 115200
DEFAULT linux
TIMEOUT 1
LABEL linux
  KERNEL /vmlinuz
  APPEND initrd=/initrd.gz console=ttyS0,115200 panic=-1 mitigations=off tsc=reliable
EOF
rm -f "$work/boot.iso"
xorriso -as mkisofs -quiet -o "$work/boot.iso" -b isolinux/isolinux.bin -c isolinux/boot.cat \
    -no-emul-boot -boot-load-size 4 -boot-info-table "$work/iso" 2>/dev/null

serial="$work/serial.log"
cat > "$work/bochsrc" <<EOF
megs: 1024
cpu: model=corei7_skylake_x, count=1, ips=400000000, reset_on_triple_fault=0
romimage: file=$bios
vgaromimage: file=$vga_bios
ata0: enabled=1, ioaddr1=0x1f0, ioaddr2=0x3f0, irq=14
ata0-master: type=cdrom, path=$work/boot.iso, status=inserted
boot: cdrom
com1: enabled=1, mode=file, dev=$serial
display_library: nogui
log: $work/bochs.log
panic: action=fatal
error: action=report
info: action=ignore
clock: sync=none, time0=local
EOF

step "boot it in Bochs (corei7_skylake_x); the guest's console: $serial"
rm -f "$serial"
timeout "$timeout_s" "$bochs" -q -f "$work/bochsrc" > "$work/bochs.out" 2>&1 < /dev/null || true
log="$work/serial.txt"
tr -d '\r' < "$serial" > "$log"
grep -a -E '^=== |^test result' "$log" || true

# Every feature of pulp's V4 (abm is lzcnt), so that the avx512 path ran the ring grid's V4 build
# and not its V3 fallback.
flags=" $(grep -a -m1 '^=== flags:' "$log" | cut -d: -f2) "
for f in sse4_2 popcnt avx avx2 bmi1 bmi2 abm fma avx512f avx512bw avx512cd avx512dq avx512vl; do
    case "$flags" in
        *" $f "*) ;;
        *) echo "FAILED: the guest CPU lacks $f (see $serial)" >&2; exit 1 ;;
    esac
done
failed=0
for suite in "${names[@]}"; do
    if ! grep -a -q "^=== status $suite 0\$" "$log"; then
        echo "FAILED: $suite under COROFSI_KERNELS=avx512 (see $serial)" >&2
        failed=1
    fi
done
[ "$failed" -eq 0 ] || exit 1
step "AVX-512 tests passed in Bochs's emulated Skylake-X"
