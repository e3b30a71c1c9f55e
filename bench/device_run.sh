#!/usr/bin/env bash
# Everything camkernels needs from a GPU visit, in one command (see ../shared/tools/warp-on-device.md):
# unpack Warp (and its CPU compiler, so cpu and cuda:0 are compared in one process), run the whole
# test suite on both devices, then the benchmarks. Results land in $OUT.
# Call 1 (carry .device/warp.part00 .device/warp-clang.so.xz):
#     cp .device/warp.part00 .device/warp-clang.so.xz /tmp/
# Call 2 (carry .device/warp.part01 .device/wheels): bash bench/device_run.sh [points|mesh|all]
set -uo pipefail
what=${1:-all}
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
if [ ! -d /tmp/site/warp ]; then
  mkdir -p /tmp/site
  cat /tmp/warp.part00 .device/warp.part01 | xz -dc | tar -x -C /tmp/site || exit 3
  xz -dc /tmp/warp-clang.so.xz > /tmp/site/warp/bin/warp-clang.so || exit 3
  python3 -m pip install -q --no-index --no-deps --target /tmp/site .device/wheels/*.whl || exit 3
fi
export PYTHONPATH=/tmp/site
python3 -m pip install -q --no-deps --no-build-isolation --no-index -e . > /dev/null 2>&1 || exit 4
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
python3 -c "import warp as wp; wp.init(); print(wp.get_devices(), wp.is_cpu_available())" | tee -a "$OUT/gpu.txt"
date -u +%Y-%m-%dT%H:%MZ | tee -a "$OUT/gpu.txt"
if [ "$what" = points ] || [ "$what" = all ]; then
  t0=$(date +%s)
  timeout 420 python3 -m pytest -q -x -p no:cacheprovider tests > "$OUT/tests.txt" 2>&1
  echo "pytest rc=$? in $(( $(date +%s) - t0 )) s" | tee -a "$OUT/tests.txt"
  tail -n 5 "$OUT/tests.txt"
  for args in "--n 100000000 --width 1920 --height 1080" \
              "--n 100000000 --width 1920 --height 1080 --cloud scene" \
              "--n 100000000 --width 1920 --height 1080 --k 4" \
              "--n 10000000 --width 1920 --height 1080 --radius 1.5" \
              "--n 10000000 --width 640 --height 480 --camera LinearPushbroom" \
              "--n 10000000 --width 640 --height 480 --camera ParaPerspective"; do
    timeout 120 python3 bench/points.py --device cuda:0 $args --reference-max 0 --repeats 20 2>&1 \
      | grep -v "^Module\|^Warp" | tee -a "$OUT/points_gpu.txt"
  done
fi
