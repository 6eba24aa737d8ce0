#!/usr/bin/env bash
# Stages the Python 3.12 wheels the GPU machine lacks beyond ../shared/device's three chunks (monalysa, yourdfpy:
# its image already has h5py, tqdm, scipy, lxml, pillow) into .device/extra (git-ignored, ~50 kB), with a take.sh
# that installs them into /root/site and installs this project without dependencies. Carry it with the 3rd chunk:
#   carry [".device/part3", ".device/extra"]
#   command: bash .device/part3/take.sh && bash .device/extra/take.sh && export PYTHONPATH=/root/site && <run>
set -euo pipefail
root=$(git rev-parse --show-toplevel)
out="$root/.device/extra"
grep -qx '/.device/' "$root/.git/info/exclude" 2>/dev/null || echo '/.device/' >> "$root/.git/info/exclude"
mkdir -p "$out"
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 --platform any \
  -d "$out" monalysa yourdfpy
cat > "$out/take.sh" <<'TAKE'
#!/usr/bin/env bash
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
python3 -m pip install -q --no-deps --no-index --target /root/site "$here"/*.whl 2>&1 | tail -2 || true
export PYTHONPATH=/root/site
python3 -m pip install -q --no-deps --no-build-isolation -e . 2>&1 | tail -2 || true
python3 -c "import h5py, tqdm, scipy, dexmani_warp.kernels; print('extras ok', h5py.__version__, scipy.__version__)"
TAKE
du -sh "$out"
