#!/usr/bin/env bash
# Creates .venv beside the project (once) and installs tplfd with its test extras into it.
# Idempotent: a second run only checks that everything is installed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
python="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
    echo "tplfd: creating $venv" >&2
    "$python" -m venv "$venv"
fi
stamp="$venv/.tplfd-installed"
if [ ! -f "$stamp" ] || [ "$root/pyproject.toml" -nt "$stamp" ]; then
    echo "tplfd: installing the project and its dependencies into $venv" >&2
    "$venv/bin/python" -m pip install --quiet --upgrade pip
    "$venv/bin/python" -m pip install --quiet -e "$root[test]"
    touch "$stamp"
fi
