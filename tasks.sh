#!/usr/bin/env bash
# Set-up and main tasks of legged_envs, from a fresh clone with nothing but Python 3.11+.
#
#   ./tasks.sh test       create .venv from requirements.lock if needed, lint, run the test suite
#   ./tasks.sh range      the physics-sensitive tests at both ends of the declared ranges: the
#                         locked stack (the newest versions allowed) and .venv-low (the lowest
#                         mujoco, gymnasium and numpy pyproject.toml allows, the rest locked)
#   ./tasks.sh lock       refresh requirements.lock from pyproject.toml (the newest versions the
#                         ranges allow, with the CPU build of torch); then run test and range
#   ./tasks.sh evaluate   evaluate every expert (long runs, gait plots, videos -> results/experts)
#                         and run the benchmark (experts, the zero-residual sanity row, and any
#                         training runs under results/*/runs -> results/benchmark)
#   ./tasks.sh benchmark  the speed benchmark
#   ./tasks.sh docs       the documentation site (Sphinx, warnings as errors) -> docs/_build/html
#   ./tasks.sh study      the learning study's grids (train/studies/*.yml) in the background-able
#                         order: the residual-start measurement, the grid, the stall-rule ablation; a rerun continues
#                         (finished runs skipped, the rest resumed); Ray on loopback only
#
# The venv is installed from requirements.lock, every package at its exact tested version, and
# installed again only when the lock or pyproject.toml changed (.venv/.installed holds their hash).
# PYTHON selects the interpreter (default python3). On a machine with a GPU, install the CUDA
# build of torch into .venv after set-up.
set -euo pipefail
cd "$(dirname "$0")"

PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
LOCK=requirements.lock
EXTRAS=(train cluster dev data docs reports video)
#: the lowest versions pyproject.toml allows, for `range` (keep in step with its dependencies)
LOW_PINS=(mujoco==4.0.1 gymnasium==1.0.0 numpy==2.0.2)
#: the packages LOW_PINS replace in the lock (mujoco's own parts included)
LOW_REPLACED='^(mujoco|mujoco-core|mujoco-studio|mujoco-studio-wasm|gymnasium|numpy)=='
#: the tests whose outcomes depend on the physics' numerics: every expert's no-fall tests, the
#: gait changes, RABBIT's transitions and Poincare checks, the paper configurations, RABBIT's
#: walking and walk-to-run sequence
PHYSICS_TESTS=(tests/test_raibert_hopper.py tests/test_quadruped.py tests/test_quad_pace.py
  tests/test_quad_bound.py tests/test_quad_run.py tests/test_rabbit_run.py tests/test_rabbit_run_env.py tests/test_paper_check.py
  tests/test_rabbit_walking.py tests/test_rabbit_walk_run.py)

stamp() { cat "$LOCK" pyproject.toml "$@" | sha256sum | cut -d' ' -f1; }

# install_venv DIR REQUIREMENTS: DIR holds exactly REQUIREMENTS and the project (editable)
install_venv() {
  local dir=$1 requirements=$2 want
  want=$(stamp "$requirements")
  [ -x "$dir/bin/python" ] || "$PYTHON" -m venv "$dir"
  if [ "$(cat "$dir/.installed" 2>/dev/null)" = "$want" ]; then
    return
  fi
  echo "tasks.sh: installing $requirements into $dir (log: $dir/install.log)"
  if ! { "$dir/bin/python" -m pip install --upgrade pip &&
    "$dir/bin/python" -m pip install -r "$requirements" &&
    "$dir/bin/python" -m pip install --no-deps --no-build-isolation -e .; } >"$dir/install.log" 2>&1; then
    tail -n 30 "$dir/install.log" >&2
    echo "tasks.sh: install into $dir failed; the whole log is $dir/install.log" >&2
    exit 1
  fi
  echo "$want" >"$dir/.installed"
}

setup() {
  install_venv "$VENV" "$LOCK"
  # shellcheck disable=SC1091
  . "$VENV/bin/activate"
}

low_requirements() {
  local file=$VENV-low/requirements.txt
  mkdir -p "$VENV-low"
  { grep -vE "$LOW_REPLACED" "$LOCK"; printf '%s\n' "${LOW_PINS[@]}"; } >"$file.new"
  cmp -s "$file.new" "$file" 2>/dev/null && rm "$file.new" || mv "$file.new" "$file"
  echo "$file"
}

export MUJOCO_GL=${MUJOCO_GL:-egl}

case "${1:-}" in
  test)
    setup
    ruff check .
    ruff format --check .
    python -m pytest -n "${PYTEST_WORKERS:-2}" tests
    ;;
  range)
    setup
    python -c 'import legged_envs; print("tasks.sh range: high end:", legged_envs.stack_line())'
    python -m pytest -n "${PYTEST_WORKERS:-2}" -q "${PHYSICS_TESTS[@]}"
    low=$(low_requirements)
    install_venv "$VENV-low" "$low"
    "$VENV-low/bin/python" -c 'import legged_envs; print("tasks.sh range: low end:", legged_envs.stack_line())'
    "$VENV-low/bin/python" -m pytest -n "${PYTEST_WORKERS:-2}" -q "${PHYSICS_TESTS[@]}"
    ;;
  lock)
    [ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet pip-tools
    # torch: the CPU build (a plain torch requirement resolves to a multi-GB CUDA build)
    extras=()
    for e in "${EXTRAS[@]}"; do extras+=(--extra "$e"); done
    CUSTOM_COMPILE_COMMAND="./tasks.sh lock" "$VENV/bin/pip-compile" --quiet --strip-extras --allow-unsafe \
      --no-emit-find-links --no-emit-index-url --upgrade "${extras[@]}" \
      --constraint constraints/torch-cpu.txt --output-file "$LOCK" pyproject.toml
    echo "tasks.sh: $LOCK refreshed; now run ./tasks.sh test and ./tasks.sh range on it"
    ;;
  evaluate)
    setup
    shift
    legged-evaluate --output results/experts "$@"
    shopt -s nullglob
    runs=(results/*/runs/*/)
    legged-benchmark --output results/benchmark ${runs[@]:+--runs "${runs[@]}"}
    ;;
  benchmark)
    setup
    shift
    python -m legged_envs.train.benchmark_speed "$@"
    ;;
  docs)
    setup
    # -E: a fresh environment every time, so the warnings of pages left unchanged are seen too
    sphinx-build -E -W --keep-going -b html docs docs/_build/html
    echo "tasks.sh: docs built: docs/_build/html/index.html"
    ;;
  study)
    setup
    shift
    # Ray binds the machine's external interface unless it has none: a private network namespace
    unshare --net bash -c 'ip link set lo up &&
      legged-sweep --grid train/studies/residual_start.yml --output results/residual_start --num-cpus 2 "$@" &&
      legged-sweep --grid train/studies/learning.yml --output results/study --num-cpus 2 "$@" &&
      legged-sweep --grid train/studies/stall_rule.yml --output results/stall_rule --num-cpus 2 "$@" &&
      legged-sweep --grid train/studies/discount.yml --output results/discount --num-cpus 2 "$@" &&
      legged-sweep --grid train/studies/sac_collapse.yml --output results/sac_collapse --num-cpus 2 "$@"' study "$@"
    ;;
  *)
    echo "usage: $0 test|range|lock|evaluate|benchmark|docs|study [extra arguments]" >&2
    exit 2
    ;;
esac
