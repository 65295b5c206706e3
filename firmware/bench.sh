#!/usr/bin/env bash
# On-target benchmarks: instructions per IMU update and per frame on Cortex-M4F and
# Cortex-M0 under QEMU, counted by firmware/qemu-plugin/insn_count.c between the marker
# stores of the bench-qemu binary, plus the flash/RAM footprint of the linked ELFs.
# Writes docs/on-target.md and the table between the on-target markers in README.md.
#
#   firmware/bench.sh            # from anywhere; needs qemu-system-arm, gcc, python3
#   firmware/bench.sh --check    # the same, but only checks that it runs (CI): writes
#                                # nothing into the tree, prints the report
#
# The Cortex-M0 code (thumbv6m-none-eabi) is counted on QEMU's mps2-an386 (a Cortex-M4
# running Armv6-M code: the same instructions execute, one by one, so the count is the
# M0's), because the 1280 × 720 mesh (45 KiB) does not fit the micro:bit's 16 KiB RAM.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
CHECK=no
[ "${1:-}" = "--check" ] && CHECK=yes

for tool in qemu-system-arm gcc python3; do
    command -v "$tool" >/dev/null || { echo "bench.sh: needs $tool" >&2; exit 1; }
done
if command -v llvm-size >/dev/null && command -v llvm-nm >/dev/null; then
    SIZE=llvm-size NM=llvm-nm
elif command -v arm-none-eabi-size >/dev/null && command -v arm-none-eabi-nm >/dev/null; then
    SIZE=arm-none-eabi-size NM=arm-none-eabi-nm
else
    echo "bench.sh: needs llvm-size/llvm-nm or arm-none-eabi-size/-nm" >&2
    exit 1
fi

TARGET_DIR="$(cargo metadata --format-version 1 --no-deps |
    sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')"
OUT="$TARGET_DIR/on-target"
mkdir -p "$OUT"

echo "== plugin"
gcc -O2 -Wall -Wextra -shared -fPIC -o "$OUT/insn_count.so" firmware/qemu-plugin/insn_count.c

# target  features  → ELFs copied to $OUT/<name>.<target>
build() { # target features...
    local t=$1
    shift
    echo "== cargo build --target $t $*"
    cargo build -q -p gyrowarp-firmware --target "$t" --release "$@"
}
build thumbv7em-none-eabihf --bin bench-qemu
cp "$TARGET_DIR/thumbv7em-none-eabihf/release/bench-qemu" "$OUT/bench-qemu.thumbv7em-none-eabihf"
build thumbv6m-none-eabi --features board-mps2-an386 --bin bench-qemu
cp "$TARGET_DIR/thumbv6m-none-eabi/release/bench-qemu" "$OUT/bench-qemu.thumbv6m-none-eabi"
# The footprint: the default boards (mps2-an386 for M4F, microbit for M0).
for t in thumbv7em-none-eabihf thumbv6m-none-eabi; do
    build "$t" --bin fusion-demo --bin fusion-demo-qemu
    for b in fusion-demo fusion-demo-qemu; do
        cp "$TARGET_DIR/$t/release/$b" "$OUT/$b.$t"
    done
done

# The flight-controller board's binary, as it is flashed (.ci/run builds it the same way).
echo "== cargo build --profile board --bin speedybee-f405"
DEFMT_LOG=info cargo build -q -p gyrowarp-firmware --target thumbv7em-none-eabihf \
    --features board-speedybee-f405-v4 --profile board --bin speedybee-f405
cp "$TARGET_DIR/thumbv7em-none-eabihf/board/speedybee-f405" "$OUT/speedybee-f405.thumbv7em-none-eabihf"

for t in thumbv7em-none-eabihf thumbv6m-none-eabi; do
    elf="$OUT/bench-qemu.$t"
    marks="$("$NM" -C "$elf" | awk '$3 ~ /^gyrowarp_firmware::bench::MARKS(::h[0-9a-f]+)?$/ { print $1 }')"
    [ -n "$marks" ] || { echo "no MARKS symbol in $elf" >&2; exit 1; }
    echo "== QEMU $t (MARKS at 0x$marks)"
    timeout 600 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native \
        -plugin "$OUT/insn_count.so,marks=0x$marks,out=$OUT/counts.$t.txt,pcs=1" \
        -kernel "$elf" </dev/null >"$OUT/stdout.$t.txt"
    grep -qx 'bench-qemu: done' "$OUT/stdout.$t.txt" || {
        cat "$OUT/stdout.$t.txt"
        echo "bench-qemu did not finish on $t" >&2
        exit 1
    }
    "$NM" -C -n --defined-only "$elf" >"$OUT/syms.$t.txt"
done

for f in "$OUT"/bench-qemu.* "$OUT"/fusion-demo.* "$OUT"/fusion-demo-qemu.* "$OUT"/speedybee-f405.*; do
    "$SIZE" "$f"
done | awk 'NR == 1 || $1 != "text"' >"$OUT/sizes.txt"

REV="$(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
if ! git diff --quiet HEAD -- core firmware 2>/dev/null; then REV="$REV+changes"; fi
python3 firmware/qemu-plugin/report.py "$OUT" "$REV" "$(qemu-system-arm --version | head -n 1)" \
    "$(rustc --version)" >"$OUT/on-target.md"

if [ "$CHECK" = yes ]; then
    cat "$OUT/on-target.md"
    exit 0
fi
cp "$OUT/on-target.md" docs/on-target.md
# The README's summary: the block between the markers.
python3 - "$OUT/on-target.md" README.md <<'PY'
import re, sys
report, readme = sys.argv[1], sys.argv[2]
text = open(report).read()
summary = text.split("<!-- summary:begin -->")[1].split("<!-- summary:end -->")[0]
r = open(readme).read()
new = re.sub(r"(<!-- on-target:begin -->).*(<!-- on-target:end -->)",
             lambda m: m.group(1) + summary + m.group(2), r, flags=re.S)
open(readme, "w").write(new)
PY
echo "wrote docs/on-target.md and README.md's on-target table"
