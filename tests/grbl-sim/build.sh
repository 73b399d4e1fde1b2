#!/usr/bin/env bash
# Builds the GRBL 1.1h simulator the GRBL tests run (tests/grbl.rs, PLATFORMD_GRBL_SIM): the
# shared peer's build (shared/peers/grbl/build.sh, beside this repository), plus three more fixes
# of grbl-sim's host glue, sreg.patch, pace.patch and hangup.patch, never of the firmware
# (README.md here says what and why).
# Usage: tests/grbl-sim/build.sh DEST [PEER]   PEER: the peer's directory, by default
# ../shared/peers/grbl beside this repository. Prints the path of grbl_sim.exe on its last line.
# Idempotent: a copy built from the same peer and patch is reused. Needs cc, make, patch.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
dest=${1:?usage: build.sh DEST [PEER]}
peer=${2:-$(dirname "$(dirname "$(dirname "$here")")")/shared/peers/grbl}
base_exe=$(bash "$peer/build.sh" "$dest/peer" | tail -n 1)
base=$dest/peer/grbl-sim-1.1h
test -x "$base_exe" && test "$base_exe" = "$base/grbl/grbl/grbl-sim/grbl_sim.exe"
out=$dest/glue
patches="sreg.patch pace.patch hangup.patch"
exe=$out/grbl/grbl/grbl-sim/grbl_sim.exe
stamp=$({ cat "$base/.built-from"; for p in $patches; do sha256sum "$here/$p"; done; } | sha256sum | cut -c1-16)
if [ ! -x "$exe" ] || [ "$(cat "$out/.built-from" 2>/dev/null)" != "$stamp" ]; then
  rm -rf "$out"
  cp -a "$base" "$out"
  for p in $patches; do
    (cd "$out" && patch -s -p1 < "$here/$p") || { echo "$p did not apply" >&2; exit 1; }
  done
  (cd "$out/grbl/grbl/grbl-sim" && make new >"$out/build.log" 2>&1) || { tail -20 "$out/build.log" >&2; exit 1; }
  echo "$stamp" > "$out/.built-from"
fi
echo "$exe"
