#!/usr/bin/env bash
# The measurements that still need a real GPU, for one `device` call each (../shared/GPU.md):
# runs on the GPU machine from the repository root, with `.gl/` (the Vulkan loader's .debs) and
# `.bin/` (a stripped release `gpgpu`, `anchors.py`, `peer_bake.py`) carried. Each job writes
# its outputs under JOB/ in a scratch folder, packed into $OUT/results.tgz after every step: the
# device tool returns only a few files a call, and a call cut off at its limit still returns what
# finished (rendered PNGs are left out). The peers (anchors.py) run in the same call as every job,
# so each call's ratios stand on their own.
#
#   scripts/gpu_run.sh JOB...
#
# Jobs (each under ten minutes on an H100; the device allows ten a call):
#   bench-full    gpgpu bench --full (every family), then anchors.py          (BENCHMARKS.md table)
#   sort          the sort family (both algorithms, pairs, f32, few and equal keys, histograms, the
#                 hash build) at 2^20, 2^24 and 2^28, the copy kernel at 2^28, then CuPy's and
#                 PyTorch's sorts, histograms and hash build (scripts/peer_sort.py)
#   core          the stream layer's fixed costs (bench core, and .bin/gpgpu-base's), then the
#                 criterion bench of a checked bind and of dispatch overhead (.bin/core-bench,
#                 built from benches/core.rs)
#   sdf           the sdf family --full: torus knots of 1k, 100k and 1M triangles at 128^3, 256^3
#                 and 512^3, each against the CPU twin
#   sdf-cube      gpgpu sdf --repeat 20 of 100k- and 1M-triangle torus knots (scripts/knot_obj.py)
#                 into 256^3 and 512^3 cubes: the speed goals' sizes, each stage timed
#   sdf-winding   gpgpu sdf --sign winding --repeat 10 of the 100k-triangle torus knot into 256^3
#                 and 512^3: the winding number sign's pass beside the bake's stages
#   ab:F,G        families F,G at the default settings, alternately with .bin/gpgpu and
#                 .bin/gpgpu-base, twice each: an A/B of two builds with its own noise
#   bench:F,G     the same for families F,G only (to split bench-full over calls if it runs long),
#                 and again with .bin/gpgpu-base where that exists (an A/B of two builds)
#   pcss          the shadow speed goals: a 1024x1024 drape frame (2M triangles, gpgpu cloth --format
#                 ply), drawn by gpgpu render at 1920x1080 with 4x MSAA and --repeat 50 (each pass's
#                 median GPU time): hard and pcss 16/32 with a 2048^2 map, the reference of 32x32
#                 maps of 1024^2; then gpgpu render sweep of that frame
#   render        the renderer at 1280x1024, 16 iterations, every method and view, 50 frames each
#   reduce-sweep  gpgpu bench --only reduce --full under GPGPU_REDUCE_TUNING specs
#   reduce-repeat the reduce family at 2^28 three times over in one process (capped and uncapped
#                 grids): whether a row's time depends on what ran before it
#   scan-sweep    gpgpu bench --only scan --full under GPGPU_SCAN_TUNING specs (chained or not)
#   cloth-sweep   gpgpu bench --only cloth --full under GPGPU_CLOTH_TUNING specs (tile shapes)
#   selfcol       self-collision's speed goal: gpgpu bench --full --only cloth --sizes 256 (the
#                 layers rows: 4 sheets of 256x256, 10 substeps, self-collision on and off, GPU
#                 time per frame and intersecting pairs at every checked frame), then a 120-frame
#                 gpgpu cloth run of it (stats.csv: intersections, min_distance at the frames it
#                 checks)
#   edt-sweep     gpgpu bench --only edt --full under GPGPU_EDT_TUNING specs, and both bakes
#   edt-cube      gpgpu edt --repeat, exact, on 256^3 with 1% scattered seeds and with a spherical
#                 shell of seeds, beside 64x512x512 with 1%: what makes a cube's EDT slow
#   edt-passes    gpgpu edt --repeat: each pass's GPU time, exact and 1+jfa, 4096^2 and 512x512x64
#   batch-worlds  batched worlds' speed goal: gpgpu cloth batch of 4,096 drape jobs of 32x32 (30
#                 substeps, 60 frames, the last one written), batched, then the first 128 of them
#                 with --no-batch (one at a time; jobs/s scales), then one 2048x2048 drape of the
#                 same particle count; each job's summary.json has its ms/frame of stepping;
#                 then gpgpu bench --only cloth --sizes 2048: GPU time per frame of the 2048^2
#                 drape and of 4,096 batched 32x32 worlds, side by side
#   checks        the cloth bench and edt-passes' transforms under GPGPU_RUNTIME_CHECKS=1 (wgpu's
#                 index clamping and loop counters back in every kernel): what leaving them out gains
#   mem           the reduce and scan families at 2^24..2^28 (copy kernel, sums, argmax, scans:
#                 bandwidth against buffer size)
#   small-sum     the reduce family at 2^20 and 2^24 and CuPy's and PyTorch's sums at those sizes
#                 (scripts/peer_sum.py): the goal for small sums
#   ill-sum       the Fast and Accurate sums of the issue's ill-conditioned input against the exact
#                 sum (scripts/ill_sum.py): whether the compensation survives the driver
#   edt2d-sweep   gpgpu edt --repeat, exact, 2048^2 and 4096^2, under GPGPU_EDT_TUNING specs (the
#                 2D x pass: envelopes or brute force, bands, values in global memory)
#   jfa-ab        gpgpu edt --repeat, 1+jfa, 4096^2 and 512x512x64, under each combination of the
#                 jump-flooding knobs (backward passes, workgroup shapes, row order), and
#                 .bin/gpgpu-base's passes
#   jfa3d-shapes  gpgpu edt --repeat, 1+jfa, four volume shapes under six jump-flooding workgroup
#                 shapes
#   edt-row       gpgpu bench --only edt,jfa --sizes 4096: the 4096^2 rows (exact, the jump-flooding
#                 variants, each in one timing scope) without the peers, for a short call, and
#                 1+jfa's passes one by one on the same card
#   mesh-cloth    the mesh cloth's speed goals: gpgpu cloth on a 1M-vertex Delaunay disc, 30
#                 substeps a 60 Hz frame, coloured and Jacobi (median GPU time per frame), the
#                 grid cloth's bench at 1024^2 beside it, then loading and welding the run's
#                 1M-vertex OBJ frame
#
# Every call also logs nvidia-smi's clocks, power and clock-event reasons every 200 ms (smi.csv).
set -uo pipefail
cd "$(dirname "$0")/.."
: "${OUT:?OUT must name the folder the results go to}"

for f in .gl/*.deb; do dpkg -x "$f" / >/dev/null; done
ldconfig
B=$PWD/.bin/gpgpu
if ! "$B" info >/dev/null 2>&1; then
    export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
fi

# Outputs are written to a scratch folder and packed into $OUT/results.tgz after every step, so
# a call that runs past the device's limit still brings back what finished.
W=$(mktemp -d)
# Clocks, power and the driver's reasons for holding the clock down, every 200 ms of the call:
# what a slow row ran at.
q=timestamp,clocks.sm,clocks.mem,power.draw,pstate,utilization.gpu,temperature.gpu
nvidia-smi --query-gpu=$q,clocks_event_reasons.active --format=csv >/dev/null 2>&1 \
    && q=$q,clocks_event_reasons.active
nvidia-smi --query-gpu=$q --format=csv -lms 200 >"$W/smi.csv" 2>&1 &
SMI=$!
trap 'kill $SMI 2>/dev/null' EXIT
pack() {
    (cd "$W" && tar czf "$OUT/results.tgz.part" --exclude='*.png' --exclude='*.npy' \
        --exclude='*.ktx2' .) && mv "$OUT/results.tgz.part" "$OUT/results.tgz"
}

# Runs a command, its output teed to $W/$job/$name.log, notes its status, and packs the results.
# A step is stopped after STEP_TIMEOUT seconds (560 unless set, under a device call's ten
# minutes; exit 124), so that one that hangs or runs long cannot take the whole call with it.
step() {
    local name=$1
    shift
    echo "+ $(env | grep '^GPGPU_' | tr '\n' ' ')$*" | tee -a "$W/$job/steps.log"
    timeout "${STEP_TIMEOUT:-560}" "$@" >"$W/$job/$name.log" 2>&1
    echo "  exit $? after ${SECONDS}s" | tee -a "$W/$job/steps.log"
    pack
}

anchors() {
    step anchors python3 .bin/anchors.py
}

# A file name for a tuning spec: letters, digits, '-' and '_' only (the device tool may leave
# other names behind).
tag() {
    local t=${1:-default}
    t=${t//[=:+]/-}
    echo "${t//,/_}"
}

for arg in "$@"; do
    job=$(tag "$arg")
    mkdir -p "$W/$job"
    SECONDS=0
    { nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv; date -u; } \
        >"$W/$job/machine.txt" 2>&1
    "$B" info >>"$W/$job/machine.txt" 2>&1
    case $arg in
    bench:*)
        step bench "$B" bench --full --only "${arg#bench:}" --out "$W/$job/bench" --force
        # A second build in .bin/gpgpu-base (say, the commit before a kernel change) runs the
        # same families, for an A/B in one call.
        if [ -x .bin/gpgpu-base ]; then
            step bench-base .bin/gpgpu-base bench --full --only "${arg#bench:}" \
                --out "$W/$job/bench-base" --force
        fi
        anchors
        ;;
    sort)
        step sort "$B" bench --full --only sort --sizes '2^20,2^24,2^28' --out "$W/$job/sort" \
            --force
        step copy "$B" bench --full --only reduce --sizes '2^28' --out "$W/$job/copy" --force
        step peer_sort python3 scripts/peer_sort.py 20,24,28
        ;;
    sdf)
        step sdf "$B" bench --full --only sdf --out "$W/$job/sdf" --force
        ;;
    sdf-cube)
        for m in 1000,50 5000,100; do
            python3 scripts/knot_obj.py "${m%,*}" "${m#*,}" "$W/$job/k${m%,*}.obj"
            for n in 256 512; do
                step "sdf-k${m%,*}-$n" "$B" sdf "$W/$job/k${m%,*}.obj" \
                    --bounds -1.8,-1.8,-1.8,1.8,1.8,1.8 --resolution "$n" --repeat 20 \
                    --out "$W/$job/k${m%,*}-$n.npy" --force
            done
        done
        rm -f "$W/$job"/*.obj
        anchors
        ;;
    sdf-winding)
        python3 scripts/knot_obj.py 1000 50 "$W/$job/k1000.obj"
        for n in 256 512; do
            step "sdf-winding-$n" "$B" sdf "$W/$job/k1000.obj" --sign winding \
                --bounds -1.8,-1.8,-1.8,1.8,1.8,1.8 --resolution "$n" --repeat 10 \
                --out "$W/$job/w-$n.npy" --force
        done
        rm -f "$W/$job"/*.obj
        ;;
    core)
        step core "$B" bench --full --only core --out "$W/$job/core" --force
        if [ -x .bin/gpgpu-base ]; then
            step core-base .bin/gpgpu-base bench --full --only core --out "$W/$job/core-base" \
                --force
        fi
        if [ -x .bin/core-bench ]; then
            CRITERION_HOME=$W/criterion step criterion .bin/core-bench --bench 'bind|dispatch' \
                --measurement-time 2 --warm-up-time 1 --noplot
        fi
        ;;
    ab:*)
        for round in 1 2; do
            for bin in "$B" .bin/gpgpu-base; do
                [ -x "$bin" ] || continue
                step "ab-$(basename "$bin")-$round" "$bin" bench --only "${arg#ab:}" \
                    --out "$W/$job/$(basename "$bin")-$round" --force
            done
        done
        ;;
    bench-full)
        step bench "$B" bench --full --out "$W/$job/bench" --force
        anchors
        ;;
    pcss)
        step cloth "$B" cloth --size 1024x1024 --frames 120 --every 120 --format ply \
            --out "$W/$job/drape" --force
        for t in hard pcss; do
            step "render-$t" "$B" render "$W/$job/drape" --frame 120 --size 1920x1080 \
                --shadows "$t" --map-size 2048 --blocker-samples 16 --filter-samples 32 \
                --repeat 50 --out "$W/$job/$t.png" --force
        done
        step render-reference "$B" render "$W/$job/drape" --frame 120 --size 1920x1080 \
            --shadows reference --map-size 1024 --reference-grid 32 --repeat 5 \
            --out "$W/$job/reference.png" --force
        step render-compare "$B" render "$W/$job/drape" --frame 120 --size 1920x1080 \
            --shadows pcss --map-size 2048 --compare-reference --reference-grid 32 \
            --out "$W/$job/pcss-compare.png" --force
        step sweep "$B" render sweep "$W/$job/drape" --frame 120 --size 1920x1080 --reps 10 \
            --out "$W/$job/sweep" --force
        rm -f "$W/$job"/drape/*.ply
        ;;
    render)
        for m in sphere sphere-bisect relief pom linear cone relaxed-cone parallax bump; do
            for v in head-on 45 grazing; do
                step "render-$m-$v" "$B" distmap render --method "$m" --view "$v" --size 1280x1024 \
                    --iterations 16 --reps 50 --out "$W/$job/$m-$v.png" --force
            done
        done
        step sweep "$B" distmap sweep --size 1280x1024 --reps 20 --out "$W/$job/sweep" --force
        anchors
        ;;
    reduce-sweep)
        for spec in "" items=8 items=16 items=8,groups=4096 items=16,groups=2048 items=4,groups=8192; do
            GPGPU_REDUCE_TUNING=$spec step "reduce-$(tag "$spec")" "$B" bench --only reduce \
                --full --out "$W/$job/reduce-$(tag "$spec")" --force
        done
        anchors
        ;;
    reduce-repeat)
        for spec in "" groups=0; do
            GPGPU_REDUCE_TUNING=$spec step "repeat-$(tag "$spec")" "$B" bench --only reduce \
                --full --sizes '2^28,2^28,2^28' --out "$W/$job/repeat-$(tag "$spec")" --force
        done
        ;;
    scan-sweep)
        for spec in "" lookback=1 lookback=1,window=8 lookback=1,window=1; do
            GPGPU_SCAN_TUNING=$spec step "scan-$(tag "$spec")" "$B" bench --only scan \
                --full --out "$W/$job/scan-$(tag "$spec")" --force
        done
        anchors
        ;;
    cloth-sweep)
        for spec in "" tile_w=32,tile_h=8 tile_w=16,tile_h=16 tile_w=32,tile_h=16 tile_w=8,tile_h=8 \
            tile_w=64,tile_h=4; do
            GPGPU_CLOTH_TUNING=$spec step "cloth-$(tag "$spec")" "$B" bench --only cloth \
                --full --out "$W/$job/cloth-$(tag "$spec")" --force
        done
        ;;
    edt-sweep)
        for spec in "" brute=0 brute2d=128 brute=512; do
            GPGPU_EDT_TUNING=$spec step "edt-$(tag "$spec")" "$B" bench --only edt,bake --full \
                --out "$W/$job/edt-$(tag "$spec")" --force
        done
        step bake256 "$B" distmap bake --out "$W/$job/a.ktx2" --npy "$W/$job/m256.npy" \
            --format r32f --repeat 50 --force
        step bake1024 "$B" distmap bake --size 1024x1024 --depth 64 --out "$W/$job/b.ktx2" \
            --npy "$W/$job/m1024.npy" --format r32f --repeat 20 --force
        anchors
        step peer_bake python3 .bin/peer_bake.py "$W/$job/m256.npy" "$W/$job/m1024.npy"
        rm -f "$W/$job"/*.npy "$W/$job"/*.ktx2
        ;;
    edt-row)
        step bench "$B" bench --only edt,jfa --sizes 4096 --out "$W/$job/bench" --force
        # The same build's passes one by one on the same card, beside the rows' single scope.
        python3 scripts/random_mask.py "$W/m2.npy" 4096,4096 0.001 1
        step passes "$B" edt "$W/m2.npy" --method 1+jfa --repeat 20 --out "$W/d.npy" --force
        rm -f "$W"/*.npy
        ;;
    jfa-ab)
        python3 scripts/random_mask.py "$W/m2.npy" 4096,4096 0.001 1
        python3 scripts/random_mask.py "$W/m3.npy" 64,512,512 0.01 2
        for spec in "" jfa_back=0 jfa_wgx=128,jfa_wgy=2 jfa_rows_span=4294967295; do
            for d in 2 3; do
                GPGPU_EDT_TUNING=$spec step "jfa-${spec:-default}-${d}d" "$B" edt "$W/m$d.npy" \
                    --method 1+jfa --repeat 20 --out "$W/d.npy" --force
            done
        done
        if [ -x .bin/gpgpu-base ]; then
            for d in 2 3; do
                step "jfa-base-${d}d" .bin/gpgpu-base edt "$W/m$d.npy" \
                    --method 1+jfa --repeat 20 --out "$W/d.npy" --force
            done
        fi
        rm -f "$W"/*.npy
        ;;
    jfa3d-shapes)
        # Jump flooding's 3D workgroup shape on volumes of several row widths (runs 33 and 34 had
        # 128x2 quads ahead of the 16x16 default at 64x512x512).
        for shape in 64,512,512 16,256,256 128,128,128 32,64,1024; do
            python3 scripts/random_mask.py "$W/m.npy" "$shape" 0.01 3
            for spec in "" jfa_wgx=256,jfa_wgy=1 jfa_wgx=128,jfa_wgy=2 jfa_wgx=64,jfa_wgy=4 \
                jfa_wgx=32,jfa_wgy=8 jfa_wgx=8,jfa_wgy=32; do
                GPGPU_EDT_TUNING=$spec step "jfa-${shape//,/x}-$(tag "$spec")" "$B" edt "$W/m.npy" \
                    --method 1+jfa --repeat 20 --out "$W/d.npy" --force
            done
        done
        rm -f "$W"/*.npy
        ;;
    edt-cube)
        python3 scripts/random_mask.py "$W/c1.npy" 256,256,256 0.01 3
        python3 scripts/random_mask.py "$W/f1.npy" 64,512,512 0.01 2
        # A spherical shell of seeds two voxels thick, as a mesh SDF's band is.
        python3 -c "import numpy as np; z,y,x=np.mgrid[:256,:256,:256]-127.5; r=np.sqrt(x*x+y*y+z*z); np.save('$W/cs.npy', (np.abs(r-90)>1).astype(np.uint8))"
        for m in c1 f1 cs; do
            step "edt-cube-$m" "$B" edt "$W/$m.npy" --repeat 20 --out "$W/d.npy" --force
        done
        rm -f "$W"/*.npy
        ;;
    edt-passes)
        python3 scripts/random_mask.py "$W/m2.npy" 4096,4096 0.001 1
        python3 scripts/random_mask.py "$W/m3.npy" 64,512,512 0.01 2
        # A second build in .bin/gpgpu-base (say, the branch before a kernel change) runs too,
        # for an A/B in one call.
        for bin in "$B" .bin/gpgpu-base; do
            [ -x "$bin" ] || continue
            for m in exact 1+jfa; do
                for d in 2 3; do
                    step "passes-$(basename "$bin")-$(tag "$m")-${d}d" "$bin" edt "$W/m$d.npy" \
                        --method "$m" --repeat 20 --out "$W/d.npy" --force
                done
            done
        done
        rm -f "$W"/*.npy
        ;;
    selfcol)
        step bench "$B" bench --full --only cloth --sizes 256 --out "$W/$job/bench" --force
        # One mesh (the last) of 262,144 particles is plenty to bring back.
        step layers "$B" cloth --scene layers --size 256x256 --substeps 10 --frames 120 \
            --every 1000 --format ply --out "$W/$job/layers" --force
        ;;
    batch-worlds)
        # 16 x 16 x 16 jobs: bending stiffness, damping and gravity swept; all batchable
        # together (one grid size, solver and feature set).
        python3 - "$W/worlds.toml" "$W/worlds128.toml" <<'PY'
import sys
def manifest(ns, nd, ng):
    v = lambda lo, hi, n: [round(lo + (hi - lo) * k / 15, 4) for k in range(n)]
    grav = [[0.0, g, 0.0] for g in v(-12.0, -6.0, ng)]
    return ('[defaults]\nframes = 60\nevery = 60\nsize = "32x32"\nsubsteps = 30\n'
            'format = "ply"\n\n[[sweep]]\nscene = "drape"\n'
            f'"constraints.bending.stiffness" = {v(0.05, 1.0, ns)}\n'
            f'"physics.damping" = {v(0.05, 2.0, nd)}\n"physics.gravity" = {grav}\n')
open(sys.argv[1], "w").write(manifest(16, 16, 16))
open(sys.argv[2], "w").write(manifest(2, 8, 8))
PY
        step batched "$B" cloth batch "$W/worlds.toml" --out "$W/$job/batched" --batch-memory 4096
        step alone "$B" cloth batch "$W/worlds128.toml" --out "$W/$job/alone" --no-batch
        step single "$B" cloth --scene drape --size 2048x2048 --substeps 30 --frames 60 \
            --every 1000 --format ply --out "$W/$job/single" --force
        # The job folders' meshes are not needed back: the summaries and the logs are.
        find "$W/$job" -name '*.ply' -delete
        pack
        step bench "$B" bench --only cloth --sizes 2048 --out "$W/$job/bench" --force
        ;;
    checks)
        export GPGPU_RUNTIME_CHECKS=1
        step cloth "$B" bench --only cloth --full --out "$W/$job/cloth" --force
        python3 scripts/random_mask.py "$W/m2.npy" 4096,4096 0.001 1
        python3 scripts/random_mask.py "$W/m3.npy" 64,512,512 0.01 2
        for m in exact 1+jfa; do
            for d in 2 3; do
                step "passes-$(tag "$m")-${d}d" "$B" edt "$W/m$d.npy" --method "$m" --repeat 20 \
                    --out "$W/d.npy" --force
            done
        done
        rm -f "$W"/*.npy
        unset GPGPU_RUNTIME_CHECKS
        ;;
    mem)
        step reduce "$B" bench --only reduce,scan --full --sizes '2^24,2^26,2^27,2^28,2^28' \
            --out "$W/$job/reduce" --force
        ;;
    small-sum)
        # The reduce family at 2^20 and 2^24, then CuPy's and PyTorch's sums at those sizes.
        step reduce "$B" bench --only reduce --full --sizes '2^20,2^24' --out "$W/$job/reduce" \
            --force
        step peer_sum python3 scripts/peer_sum.py
        ;;
    ill-sum)
        step ill_sum python3 scripts/ill_sum.py "$B" "$W" 20 22
        ;;
    edt2d-sweep)
        python3 scripts/random_mask.py "$W/m2k.npy" 2048,2048 0.001 1
        python3 scripts/random_mask.py "$W/m4k.npy" 4096,4096 0.001 1
        for spec in "" global=1 band=32 band=64 brute2d=128 brute2d=128,global=1 \
            brute2d=128,band=32 brute2d=128,band=64; do
            for m in m2k m4k; do
                GPGPU_EDT_TUNING=$spec step "$m-$(tag "$spec")" "$B" edt "$W/$m.npy" \
                    --method exact --repeat 20 --out "$W/d.npy" --force
            done
        done
        rm -f "$W"/*.npy
        ;;
    mesh-cloth)
        # A 1M-vertex irregular disc (577 rings: 1,000,519 particles), stretch and bending,
        # 30 substeps of one iteration per 60 Hz frame, Gauss-Seidel and Jacobi: the summary's
        # `gpu` line is the median GPU time per frame; beside it the grid cloth at 1024^2 (the
        # cloth bench's rows). Then the last frame's 1M-vertex OBJ loaded and welded as a mesh
        # cloth (the summary's `build` line times it).
        # The runs write into a scratch folder of their own (a 1M-vertex frame is ~100 MB, too
        # big to pack); their summaries are the steps' logs, their stats.csv copied.
        S=$(mktemp -d)
        for m in colored jacobi; do
            cat >"$S/disc-$m.toml" <<EOF2
name = "disc-1m"
[cloth]
builtin = { shape = "disc", size = 2.0, resolution = 577 }
rotate = [-90, 0, 0]
translate = [0, 2, 0]
[solver]
substeps = 30
iterations = 1
method = "$m"
[[colliders]]
shape = "sphere"
center = [0, 1, 0]
radius = 0.6
EOF2
            step "disc-$m" "$B" cloth "$S/disc-$m.toml" --frames 60 --every 60 \
                --out "$S/disc-$m" --force
            cp "$S/disc-$m/stats.csv" "$W/$job/disc-$m-stats.csv" 2>/dev/null
        done
        step grid "$B" bench --only cloth --sizes 1024 --out "$W/$job/grid" --force
        printf '[cloth]\nmesh = "%s"\n' "$S/disc-colored/frame_00060.obj" >"$S/load.toml"
        step load-weld "$B" cloth "$S/load.toml" --frames 1 --out "$S/load" --force
        rm -rf "$S"
        ;;
    *)
        echo "unknown job $arg (sort, sdf, core, ab:F,G, bench-full, bench:F,G, render, reduce-sweep, reduce-repeat, scan-sweep, cloth-sweep, selfcol, edt-sweep, edt-passes, checks, mem, small-sum, ill-sum, edt2d-sweep, mesh-cloth)" >&2
        exit 2
        ;;
    esac
done

pack
