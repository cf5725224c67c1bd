#!/usr/bin/env bash
# Installs what greentime's tests need beyond Rust crates: SUMO 1.28 from the `eclipse-sumo`
# PyPI package (its `sumo` binary is the reference simulator the tests compare against).
set -euo pipefail
want="1.28.0"
have=$(python3 -c "import sumo, importlib.metadata as m; print(m.version('eclipse-sumo'))" 2>/dev/null || true)
if [ "$have" != "$want" ]; then
  python3 -m pip install --quiet --disable-pip-version-check "eclipse-sumo==$want"
fi
home=$(python3 -c "import sumo; print(sumo.SUMO_HOME)")
# not `| head -n 1`: with pipefail, sumo may die of SIGPIPE and fail the script
version=$("$home/bin/sumo" --version)
echo "${version%%$'\n'*}"
# Mosquitto, the external MQTT broker of `serve`'s tests (Debian's package); skipped when present
if ! command -v mosquitto >/dev/null 2>&1 && [ ! -x /usr/sbin/mosquitto ]; then
  if ! apt-get install -y -qq mosquitto >/dev/null 2>&1; then
    apt-get update -qq >/dev/null
    apt-get install -y -qq mosquitto >/dev/null
  fi
fi
echo "mosquitto $(dpkg-query -W -f='${Version}' mosquitto 2>/dev/null || echo '?')"
