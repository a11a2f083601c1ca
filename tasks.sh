#!/usr/bin/env bash
# Set-up and main tasks of legged_envs, from a fresh clone with nothing but Python 3.10+.
#
#   ./tasks.sh test       create .venv if needed, install, lint, run the test suite
#   ./tasks.sh evaluate   create .venv if needed, install, evaluate every expert (long runs, gait
#                         plots, videos -> results/experts) and run the benchmark (experts, the
#                         zero-residual sanity row, and any training runs under results/*/runs
#                         -> results/benchmark)
#   ./tasks.sh benchmark  create .venv if needed, install, run the speed benchmark
#
# PYTHON selects the interpreter (default python3). The CPU build of PyTorch is installed
# first; on a machine with a GPU, install the CUDA build of torch into .venv instead.
set -euo pipefail
cd "$(dirname "$0")"

PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
TORCH_VERSION=${TORCH_VERSION:-2.13.0}

setup() {
  if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
  fi
  # shellcheck disable=SC1091
  . "$VENV/bin/activate"
  python -m pip install --quiet --upgrade pip
  python -c "import torch" 2>/dev/null || python -m pip install --quiet "torch==$TORCH_VERSION"
  python -m pip install --quiet -e ".[train,cluster,dev]"
}

export MUJOCO_GL=${MUJOCO_GL:-egl}

case "${1:-}" in
  test)
    setup
    ruff check .
    ruff format --check .
    python -m pytest -n "${PYTEST_WORKERS:-2}" tests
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
    python -m train.benchmark_speed "$@"
    ;;
  *)
    echo "usage: $0 test|evaluate|benchmark [extra arguments]" >&2
    exit 2
    ;;
esac
