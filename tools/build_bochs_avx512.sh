#!/usr/bin/env bash
# Build the Bochs that tools/test_avx512_bochs.sh runs the AVX-512 kernel tests in.
#
#   bash tools/build_bochs_avx512.sh SRC [DEST]
#
# SRC is a Bochs 3.0 (or newer) source tree: the folder holding `configure` (in the GitHub
# repository bochs-emu/Bochs, its `bochs/` folder). DEST (default: target-bochs/bochs) gets the
# binary; the script prints its path. ≈ 5 min on 2 cores.
#
# Why not a packaged Bochs:
# - Debian 12's Bochs 2.7 misreports the XSAVE area's size on its AVX-512 CPU models
#   ("XSAVE consistency problem" at boot), and Linux then turns XSAVE, and so AVX, off.
# - Bochs 3.0 decodes an EVEX gather whose index register is zmm16–31 as #UD: the decoder folds
#   EVEX.V' into the VSIB index, as the SDM says, but then also counts it as a non-zero vvvv
#   operand that the instruction does not take. LLVM emits such gathers in coro-core's AVX-512
#   element kernels (`vgatherdpd (%rsi,%xmm19,1),%ymm1{%k1}`), so the unfixed emulator stops those
#   tests with SIGILL. A real AVX-512 CPU runs them. The one-line fix below clears V' from vvvv
#   once the index has taken it (checked on the GitHub snapshot of 22 August 2026, 783b58fd).
set -euo pipefail

src="${1:?usage: build_bochs_avx512.sh SRC [DEST]}"
dest="${2:-target-bochs/bochs}"
[ -x "$src/configure" ] || { echo "build_bochs_avx512: no configure in $src" >&2; exit 2; }
decoder="$src/cpu/decoder/fetchdecode32.cc"
anchor='i->setSibIndex(i->sibIndex() | (vvv & 0x10));'
if ! grep -q 'corofsi: EVEX.V' "$decoder"; then
    grep -qF "$anchor" "$decoder" || {
        echo "build_bochs_avx512: the VSIB line to fix is not in $decoder (another Bochs version?)" >&2
        exit 2
    }
    sed -i "s#^\( *\)i->setSibIndex(i->sibIndex() | (vvv \& 0x10));#&\n\1vvv \&= 0xf; // corofsi: EVEX.V' went to the VSIB index; only vvvv must be 1111b#" "$decoder"
    grep -q 'corofsi: EVEX.V' "$decoder" || { echo "build_bochs_avx512: the fix did not apply" >&2; exit 2; }
fi

cd "$src"
./configure --enable-x86-64 --enable-cpu-level=6 --enable-avx --enable-evex --enable-all-optimizations \
    --disable-debugger --with-nogui --with-term=no --enable-pci --disable-usb --disable-sb16 \
    --disable-es1370 --disable-ne2000 --disable-plugins --disable-docbook > configure.log
make -j"$(nproc)" > make.log
cd - > /dev/null
mkdir -p "$(dirname "$dest")"
cp "$src/bochs" "$dest"
[ -f "$src/bios/BIOS-bochs-latest" ] && cp "$src/bios/BIOS-bochs-latest" "$(dirname "$dest")/"
echo "$dest"
