#!/bin/sh
# The shipped signatures serve any block length (docs/theory.md §6): a planet spall and a
# sun crack of the seed's size, simulated at 890 rpm with 0.02 g of sensor noise, are
# diagnosed with 8, 16, 48 and 96 carrier revolutions a block against etc/signatures.json
# (the model's reference, no baseline). No block names a component that is not damaged.
# The crack is named in every block; the spall from 48 revolutions on, where its lines
# (multiples of 1/24 carrier order) fall on bins: in 8- and 16-revolution blocks they sit
# between bins, and the planar model's one-flank spall (its comb some 50 dB under the mesh
# lines) is not read there. Where named, the severity (1 = the seed's defect) stays within
# 0.6-1.6 (except a crack's at 8 revolutions, where no sun line is read on its own); no
# output holds a NaN.
. tests/integration/lib/common.sh

for cond in spall crack; do
	"$GW" simulate -p steady:890 -C "$cond" -r 4096 -d 70 -n 0.02 -o "$tmp/$cond.wav" \
		>/dev/null 2>&1 || fail "simulate $cond"
done
for revs in 8 16 48 96; do
	awk -v r="$revs" '/^\[/ { sec = $0 } sec == "[analysis]" && /^block_carrier_revs =/ \
		{ $0 = "block_carrier_revs = " r } { print }' etc/gearwatch.conf >"$tmp/g$revs.conf"
	for cond in spall crack; do
		"$GW" diagnose -c "$tmp/g$revs.conf" -s etc/signatures.json --json "$tmp/$cond.wav" \
			>"$tmp/$cond.$revs.json" 2>"$tmp/err" || fail "diagnose $cond $revs: $(cat "$tmp/err")"
		"$GW" diagnose -c "$tmp/g$revs.conf" -s etc/signatures.json "$tmp/$cond.wav" \
			>"$tmp/$cond.$revs.txt" 2>"$tmp/err" || fail "diagnose $cond $revs: $(cat "$tmp/err")"
		! grep -qi nan "$tmp/$cond.$revs.json" "$tmp/$cond.$revs.txt" ||
			fail "$cond $revs: NaN in the output"
	done
done
$PY - "$tmp" <<'PYEOF' || fail "block lengths"
import json, sys
tmp = sys.argv[1]
want = {"spall": ("planet", "spall"), "crack": ("sun", "crack")}
for revs in (8, 16, 48, 96):
    for cond, (comp, kind) in want.items():
        blocks = [json.loads(l) for l in open(f"{tmp}/{cond}.{revs}.json")]
        # 70 s: 2 blocks of 96 revolutions (32.8 s at 890 rpm) up to 25 of 8
        assert len(blocks) >= 2, (cond, revs, len(blocks))
        sev = []
        named = cond == "crack" or revs >= 48
        for b in blocks:
            assert b["status"] == "diagnosed", (cond, revs, b)
            comps = [f["component"] for f in b["faults"]]
            assert comps == ([comp] if named else []), (cond, revs, b["block"], b["faults"],
                                                         b["z"])
            if not comps:
                continue
            f = b["faults"][0]
            assert f["kind"] == kind, f
            hi = f["severity_high"]   # null: the interval reaches the top of the scan
            assert f["severity_low"] <= f["severity"] <= (hi if hi is not None else 1e9), f
            assert 0 < f["confidence"] <= 1, f
            sev.append(f["severity"])
        # at 8 revolutions no sun line is read on its own (every one shares its bin with the
        # planet comb, docs/theory.md §3): a crack is seen only through what its lines leak
        # into others, and its severity is not measured (it runs to the top of the scan)
        if not (cond == "crack" and revs == 8):
            assert all(0.6 < s < 1.6 for s in sev), (cond, revs, sev)
        other = max(max(v for k, v in b['z'].items() if k != comp) for b in blocks)
        if named:
            print(f"{cond} {revs:2d} revolutions: {len(blocks):2d} blocks, all {comp}, severity "
                  f"{min(sev):.2f}-{max(sev):.2f}, other z max {other:.1f}")
        else:
            print(f"{cond} {revs:2d} revolutions: {len(blocks):2d} blocks, none named, {comp} "
                  f"z max {max(b['z'][comp] for b in blocks):.1f}, other z max {other:.1f}")
PYEOF
grep -q "worst state danger, planet (reference model)" "$tmp/spall.48.txt" ||
	fail "text: $(tail -n 1 "$tmp/spall.48.txt")"
echo "crack at 8, 16, 48, 96 revolutions a block, spall at 48 and 96, none misnamed: OK"
