#!/usr/bin/env bash
# Builds the example custom laws (ckcm-law ABI 1, docs/custom-laws.md) from their Zig
# sources into $CARGO_TARGET_DIR/custom-laws (default target/custom-laws):
#   pd.wasm              a plain PD            (examples/custom-laws/pd.zig)
#   syn_tde_nftsmc.wasm  the paper's law       (examples/custom-laws/syn_tde_nftsmc.zig)
# Zig comes from the Python registry (pip's `ziglang`, pinned below) into the venv
# target/zig-venv, installed once; it builds freestanding wasm32 with no libc.
#
#   examples/custom-laws/build.sh            install Zig if missing, build both
#   examples/custom-laws/build.sh --check    exit 1 (saying what) if a module is missing
set -euo pipefail
cd "$(dirname "$0")/../.."

zig_version=0.17.1
target=${CARGO_TARGET_DIR:-$PWD/target}
out=$target/custom-laws
venv=$PWD/target/zig-venv
laws=(pd syn_tde_nftsmc)

say() { printf 'custom-laws/build.sh: %s\n' "$*" >&2; }

if [ "${1:-}" = --check ]; then
    for law in "${laws[@]}"; do
        [ -f "$out/$law.wasm" ] || { say "missing: $out/$law.wasm"; exit 1; }
    done
    exit 0
fi

zig() { "$venv/bin/python" -m ziglang "$@"; }
if ! [ -x "$venv/bin/python" ] || [ "$(zig version 2>/dev/null)" != "$zig_version" ]; then
    say "installing ziglang $zig_version into $venv"
    rm -rf "$venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q "ziglang==$zig_version"
fi

mkdir -p "$out"
for law in "${laws[@]}"; do
    # -rdynamic exports what the SDK @exports; a 32 KiB stack keeps the module's memory
    # a few pages, far under the runtime's 1 MiB cap.
    zig build-exe -target wasm32-freestanding -fno-entry -O ReleaseSmall -rdynamic \
        --stack 32768 --dep ckcm_law -Mroot="examples/custom-laws/$law.zig" \
        -Mckcm_law=sdk/zig/ckcm_law.zig --cache-dir "$target/zig-cache" \
        --global-cache-dir "$target/zig-cache" -femit-bin="$out/$law.wasm"
done
say "built ${laws[*]/%/.wasm} into $out"
