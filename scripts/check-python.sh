#!/usr/bin/env bash
# `pip install .` into a fresh virtual environment (seeing Debian's numpy and pytest), then the
# Python tests and the example script against the installed package, from outside the tree.
# Reuses build/ (scripts/build.sh) for the module. CI runs this after scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -d build ] || scripts/build.sh
venv=$PWD/build/venv-check
rm -rf "$venv"
/usr/bin/python3 -m venv --system-site-packages "$venv"
"$venv"/bin/pip install --quiet --disable-pip-version-check . >&2
rm -rf build/setuptools python/hmtkit.egg-info
where=$(cd /tmp && "$venv"/bin/python -c "import hmtkit, os; print(os.path.dirname(hmtkit.__file__))")
echo "check-python: hmtkit $("$venv"/bin/python -c 'import hmtkit; print(hmtkit.__version__)') installed in $where" >&2
case "$where" in "$venv"/*) ;; *) echo "check-python: imported hmtkit from $where, not from the venv" >&2; exit 1 ;; esac
HMT_SOURCE_DIR=$PWD HMT_BINARY=$PWD/build/cli/hmt "$venv"/bin/python -m pytest -q -p no:cacheprovider python/tests
"$venv"/bin/python python/examples/steady_table.py --check
