#!/bin/sh
# The README's main job, tools/demo, end to end: the diagnosis names the spalled planet.
set -eu
out=$(mktemp)
trap 'rm -f "$out"' EXIT
GW_BUILD="${GW_BUILD:-build}" timeout 300 sh tools/demo >"$out" 2>&1 || { cat "$out"; exit 1; }
grep -q "^alarm\.rig1 #1 t=32\.83s danger (changed) .*{planet spall severity" "$out" ||
	{ echo "FAIL: no danger alarm naming the planet spall at 32.83 s:"; cat "$out"; exit 1; }
grep -q "^status\.rig1 .* stopped (final) .* alarm=danger" "$out" ||
	{ echo "FAIL: the final status does not carry the danger state:"; cat "$out"; exit 1; }
! grep -q "{sun\|{ring" "$out" || { echo "FAIL: a healthy component was blamed:"; cat "$out"; exit 1; }
echo ok
