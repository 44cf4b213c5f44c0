#!/usr/bin/env bash
# The package as a user gets it: a wheel built from this checkout, installed (not editable) into
# a fresh venv, used from a directory outside the repo. Run by .ci/run after the test suite.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python -m venv "$work/venv"
py="$work/venv/bin/python"
"$py" -m pip install -q --upgrade pip
"$py" -m pip wheel -q --no-deps -w "$work/dist" "$repo"
"$py" -m pip install -q -c "$repo/constraints.txt" "$work"/dist/marine_rl-*.whl
cd "$work"
"$py" - <<'PY'
import marine_rl, pathlib
assert "site-packages" in marine_rl.__file__, marine_rl.__file__
from marine_rl.dynamics import ShipParams
from marine_rl.envs import make_env
print("ShipParams.load('usv7').L =", ShipParams.load("usv7").L)
print("make_env('collision'):", make_env("collision", num_envs=2).batch_size)
PY
"$work/venv/bin/marine-rl-train" +scenario=navigation +algo=maddpg +experiment=smoke \
    experiment.output_dir="$work/smoke" > "$work/train.out"
tail -n 1 "$work/train.out" | "$py" -c "import json, sys; print('smoke training:', json.load(sys.stdin)['episodes'], 'episodes')"
MARINE_RL_MODELS="$repo/models" "$work/venv/bin/marine-rl-evaluate" collision_maddpg episodes=50 \
    output_dir="$work/eval" | tail -n 1 > "$work/eval.json"
"$py" -c "import json; print('evaluate collision_maddpg by name:', json.load(open('$work/eval.json'))['success_rate'])"
MARINE_RL_MODELS="$repo/models" "$work/venv/bin/marine-rl-evaluate" collision_maddpg \
    scenario.file=imazu output_dir="$work/imazu" | tail -n 1 > "$work/imazu.json"
"$py" -c "import json; print('the shipped Imazu file:', json.load(open('$work/imazu.json'))['cases_total'], 'cases')"
"$py" "$repo/tests/readme_snippets.py" "$repo/README.md"
echo "wheel check: ok"
