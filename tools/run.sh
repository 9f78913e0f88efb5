#!/bin/sh
# Run a command inside the project's virtual environment, creating it first if needed.
#
#   tools/run.sh mtusp demo          # the main job on its embedded default
#   tools/run.sh python -m pytest    # the test suite
#
# The environment lives in .venv at the top of the clone (MTUSP_VENV overrides). It is made
# with `python3 -m venv` (no `python` and no system-wide pip needed: a Debian or Ubuntu
# "externally managed" Python is fine), and the project is installed into it, editable, with
# its test extra, whenever pyproject.toml is newer than the last install.
set -eu
top=$(cd "$(dirname "$0")/.." && pwd)
venv=${MTUSP_VENV:-$top/.venv}
py=${PYTHON:-python3}

if [ $# -eq 0 ]; then
    echo "usage: tools/run.sh COMMAND [ARGS...]   (e.g. tools/run.sh mtusp demo)" >&2
    exit 2
fi
command -v "$py" >/dev/null 2>&1 || { echo "tools/run.sh: $py not found: install Python 3.11 or newer" >&2; exit 2; }
"$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' ||
    { echo "tools/run.sh: $("$py" --version 2>&1) is too old: mtusp needs Python 3.11 or newer" >&2; exit 2; }

if [ ! -x "$venv/bin/python" ]; then
    echo "tools/run.sh: creating the virtual environment $venv" >&2
    if ! "$py" -m venv "$venv" >/dev/null 2>&1; then
        # Debian/Ubuntu without python3-venv: ensurepip is missing. Make the venv without pip
        # and install into it with the system's pip (which only refuses the system prefix).
        rm -rf "$venv"
        "$py" -m venv --without-pip "$venv" ||
            { echo "tools/run.sh: cannot create a virtual environment: install python3-venv" >&2; exit 2; }
    fi
fi

stamp=$venv/.mtusp-installed
if [ ! -f "$stamp" ] || [ "$top/pyproject.toml" -nt "$stamp" ]; then
    echo "tools/run.sh: installing mtusp and its test extra into $venv (once; a minute or two)" >&2
    if "$venv/bin/python" -m pip --version >/dev/null 2>&1; then
        "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e "$top[test]"
    elif "$py" -m pip --version >/dev/null 2>&1; then
        "$py" -m pip --python "$venv/bin/python" install --quiet --disable-pip-version-check -e "$top[test]"
    else
        echo "tools/run.sh: no pip: install python3-venv (or python3-pip)" >&2
        exit 2
    fi
    touch "$stamp"
fi

# compile the planner's kernels (numba caches them) now, not in the first plan's time: after the
# install, and again whenever a planner source changed since (a pull)
kstamp=$venv/.mtusp-kernels
if [ ! -f "$kstamp" ] || [ -n "$(find "$top/mtusp" -name '*.py' -newer "$kstamp" 2>/dev/null | head -n 1)" ]; then
    "$venv/bin/python" -c "from mtusp.warmup import warm; warm()"
    touch "$kstamp"
fi

PATH=$venv/bin:$PATH
export PATH VIRTUAL_ENV=$venv
exec "$@"
