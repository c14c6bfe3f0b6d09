#!/usr/bin/env bash
# The project's tests: the whole suite on the adapter the layer picks (lavapipe on a machine with
# no GPU), then the GPU paths again on the OpenGL fallback (llvmpipe), so it keeps working, then
# the API docs, with a broken intra-doc link an error.
#
# The GL pass runs one test at a time (wgpu's GL backend times out on a context shared by
# threads) and skips the distance-transform tests, which take minutes on llvmpipe's GL and
# exercise no GL-specific path that the primitives do not: the layer, the primitives on their
# no-subgroup paths (GL has no subgroups), the cloth solver against its CPU twin, and the
# displacement renderer (textures and samplers through GL), and the rasteriser (render
# pipelines, integer targets and multisampling through GL).
#
# It runs the test binaries the first pass built: `cargo test -p X` would resolve features for X
# alone and rebuild much of the dependency tree (minutes, and gigabytes of a CI disk).
set -euo pipefail
# The physical path: cargo reports sources by it, even under a symlinked checkout.
cd -P "$(dirname "$0")/.."
cargo test --workspace

# Nothing is rebuilt here; cargo's messages go to the log only if it fails.
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! artifacts=$(cargo test --workspace --no-run --message-format=json 2>"$log"); then
    cat "$log" >&2
    exit 1
fi
# The test executable built from source file $1 (relative to the root).
exe() {
    local e
    e=$(grep -F "\"src_path\":\"$PWD/$1\"" <<<"$artifacts" |
        sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | head -n 1)
    if [ -z "$e" ]; then
        echo "scripts/test.sh: no test binary was built from $1" >&2
        return 1
    fi
    echo "$e"
}
# The tests of source $1 on GL, run from package folder $2 (as cargo would), arguments after.
gl() {
    local e
    e=$(exe "$1")
    echo "+ WGPU_BACKEND=gl $1 --test-threads=1 ${*:3}"
    (cd "$2" && WGPU_BACKEND=gl "$e" --test-threads=1 "${@:3}")
}
gl tests/core.rs .
gl kernels/src/lib.rs kernels --skip edt
gl cloth/tests/gpu.rs cloth
gl cloth/tests/mesh_collider.rs cloth
gl cloth/tests/worlds.rs cloth
gl cloth/tests/selfcol.rs cloth
gl cloth/tests/picture.rs cloth
gl cloth/tests/mesh_gpu.rs cloth
gl distmap/tests/render.rs distmap
gl distmap/tests/sdf.rs distmap
gl raster/tests/render.rs raster

# The docs of every crate of the workspace; a link to an item that does not exist fails.
echo "+ cargo doc --workspace --no-deps (broken intra-doc links denied)"
RUSTDOCFLAGS="${RUSTDOCFLAGS:-} -D rustdoc::broken_intra_doc_links" cargo doc --workspace --no-deps
