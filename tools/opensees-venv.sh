#!/usr/bin/env bash
# A virtual environment with openseespy (tools/opensees-requirements.txt) in DIR, for
# tests/opensees_building.rs: `PIDLAB_OPENSEES_PYTHON=DIR/bin/python cargo test --test
# opensees_building`. openseespy's Linux build links the system's BLAS and LAPACK; as root with
# apt-get they are installed here (Debian's libblas3, liblapack3).
set -euo pipefail
dir="${1:?usage: tools/opensees-venv.sh DIR}"
here="$(cd "$(dirname "$0")" && pwd)"
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null && ! ldconfig -p | grep -q 'liblapack.so.3'; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libblas3 liblapack3 >/dev/null
fi
[ -x "$dir/bin/python" ] || python3 -m venv "$dir"
"$dir/bin/python" -m pip install -q --disable-pip-version-check -r "$here/opensees-requirements.txt"
"$dir/bin/python" -c 'import openseespy.opensees' >/dev/null
echo "$dir/bin/python"
