#!/usr/bin/env bash
# The one prepared GPU check: CUDA tests, env throughput up to 65 536 envs, and
# training speed on cuda. Results land in $OUT (the device tool's output folder) or
# benchmarks/results. About 8 minutes on one H100.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-benchmarks/results}"
pip install -q -c constraints.txt -e ".[dev,bench]" 2>&1 | tail -n 2 || true
python -m pytest -q -p no:nbmake -o addopts="--import-mode=importlib" \
  tests/dynamics/test_mmg.py tests/comm/test_channels.py tests/test_train.py -k cuda
python benchmarks/env_throughput.py --device cuda --sizes 1,1024,16384,65536 \
  --channel-sizes 65536 --no-profile --out "$out"
timeout 300 python benchmarks/train_speed.py --device cuda --cases collision --out "$out" || true
