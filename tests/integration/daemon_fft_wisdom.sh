# FFTW wisdom in the state directory: a first run plans its FFTs and writes fftw-wisdom and
# fftwf-wisdom there; a second run takes every plan from them (its log says so, and it writes
# nothing new); files that cannot be used (corrupt, of another FFTW version, no regular file)
# are warned about by path and reason, planned without and replaced; a reload to new block
# sizes writes their plans. Every replay's features and spectra, as the history holds them
# (doubles, compared bit for bit), are the same.
. tests/integration/lib/common.sh

$PY "$LIB/gen_recording.py" "$tmp/spall.wav" --seconds 12 --fault spall
replay_conf "$tmp/r.conf" "$tmp/spall.wav"
st=$tmp/state
dw=$st/fftw-wisdom
sw=$st/fftwf-wisdom

run() { # run NAME: a replay into $st, its log as $tmp/NAME.err, its history kept
	gw_daemon_collect "$tmp/$1.jsonl" -l "$tmp/$1.err" "$tmp/r.conf"
	mv "$st/history.sqlite" "$tmp/$1.sqlite"
	rm -f "$st/events.jsonl"
}
has() { # has NAME TEXT: the log of run NAME holds TEXT
	grep -qF -- "$2" "$tmp/$1.err" || fail "run $1: no '$2' in its log: $(cat "$tmp/$1.err")"
}
lacks() {
	! grep -qF -- "$2" "$tmp/$1.err" || fail "run $1: '$2' in its log: $(cat "$tmp/$1.err")"
}

# 1: no wisdom yet: planned, both files written
run first
has first "new plans"
has first "entries written to $dw"
has first "entries written to $sw"
lacks first "FFTW wisdom"
head -c 25 "$dw" | grep -q '^(fftw-3[^ ]* fftw_wisdom' || fail "$dw: $(head -c 80 "$dw")"
head -c 25 "$sw" | grep -q '^(fftw-3[^ ]* fftwf_wisdom' || fail "$sw: $(head -c 80 "$sw")"
cp "$dw" "$tmp/dw.first"
cp "$sw" "$tmp/sw.first"
ls -a "$st" | grep -q '^\.fftw' && fail "a temporary wisdom file left in $st: $(ls -a "$st")"

# 2: every plan from the files, nothing new to write, the files untouched
touch -d '2000-01-01' "$dw" "$sw"
run second
has second "entries from $dw"
has second "every plan from $dw and $sw, nothing new"
lacks second "new plans"
lacks second "FFTW wisdom"
cmp -s "$dw" "$tmp/dw.first" && cmp -s "$sw" "$tmp/sw.first" || fail "the wisdom changed"
[ -z "$(find "$dw" "$sw" -newermt '2001-01-01')" ] || fail "a wisdom file was rewritten"

# 3: a torn double file (its first half) and a single one of another FFTW version: warned,
# replaced
head -c $(($(wc -c <"$tmp/dw.first") / 2)) "$tmp/dw.first" >"$dw"
sed '1s/^(fftw-[^ ]* /(fftw-2.9.9 /' "$tmp/sw.first" >"$sw"
run third
has third "<4>gearwatchd: $dw: corrupt FFTW wisdom (FFTW cannot parse it)"
has third "planned from scratch and the file replaced"
has third "<4>gearwatchd: $sw: FFTW wisdom of \"fftw-2.9.9 fftwf_wisdom\", not of this \"fftw-3"
has third "another FFTW version"
has third "entries written to $dw"
has third "entries written to $sw"

# 4: something that is no file, and a double file in place of the single one
rm -f "$dw"
mkfifo "$dw"
cp "$tmp/dw.first" "$sw"
run fourth
has fourth "<4>gearwatchd: $dw: not a regular file"
has fourth "<4>gearwatchd: $sw: FFTW wisdom of \"fftw-3"
has fourth "fftw_wisdom\", not of this \"fftw-3"

# 4b: wisdom of another build of the same version (another solver signature)
sed '1s/ #x[0-9a-f]* / #x12345678 /' "$tmp/dw.first" >"$dw"
run fourthb
has fourthb "<4>gearwatchd: $dw: FFTW wisdom of another build of fftw-3"
has fourthb "(solver signature #x12345678"
[ -f "$dw" ] || fail "$dw: not replaced by a file"

# 5: the replaced files are good wisdom again
run fifth
has fifth "every plan from $dw and $sw, nothing new"
lacks fifth "FFTW wisdom"
for w in dw sw; do
	eval f=\$$w
	sort "$f" >"$tmp/$w.now"
	sort "$tmp/$w.first" >"$tmp/$w.then"
	cmp -s "$tmp/$w.now" "$tmp/$w.then" || fail "$f: other wisdom than the first run's"
done

# 6: a reload to other block sizes plans them, and what it planned goes to the files
$PY "$LIB/gen_recording.py" "$tmp/live.wav" --seconds 5
replay_conf "$tmp/live.conf" "$tmp/live.wav"
conf_set "$tmp/live.conf" source realtime true
cp "$dw" "$tmp/dw.before"
gw_collect_start "$tmp/live.jsonl" --until-final --timeout 30
gw_daemon_start -l "$tmp/live.err" "$tmp/live.conf"
wait_grep 10 "$tmp/live.err" "start" -F "every plan from $dw"
conf_set "$tmp/live.conf" analysis block_carrier_revs 3
kill -HUP "$gw_daemon_pid"
gw_daemon_wait 30 || fail "gearwatchd exit $?: $(cat "$tmp/live.err")"
gw_collect_wait || fail "the subscriber failed"
sed -n '/reloaded/,$p' "$tmp/live.err" | grep -qF "new plans" ||
	fail "no new plans written after the reload: $(cat "$tmp/live.err")"
[ "$(wc -l <"$dw")" -gt "$(wc -l <"$tmp/dw.before")" ] || fail "$dw: no more entries after the reload"

$PY - "$tmp" <<'PYEOF'
import json, sqlite3, struct, sys
tmp = sys.argv[1]

def history(name):
    db = sqlite3.connect("%s/%s.sqlite" % (tmp, name))
    # the doubles as their bits: "identical" means to the bit, not within a tolerance
    pts = [(n, t, struct.pack("<d", v).hex()) for n, t, v in db.execute(
        "SELECT s.name, p.t_ms, p.value FROM points p JOIN series s ON s.id = p.series "
        "ORDER BY s.name, p.t_ms")]
    spec = list(db.execute("SELECT sensor, block, n, amp FROM spectra ORDER BY sensor, block"))
    return pts, spec

def features(name):
    return [m["msg"]["features"] for m in map(json.loads, open("%s/%s.jsonl" % (tmp, name)))
            if m["topic"].startswith("features.")]

ref_pts, ref_spec = history("first")
assert len(ref_pts) > 100 and len({p[0] for p in ref_pts}) > 20, len(ref_pts)
assert len(ref_spec) >= 4 and all(len(s[3]) > 100 for s in ref_spec), len(ref_spec)
ref_feat = features("first")
assert len(ref_feat) == 4, len(ref_feat)
for name in ("second", "third", "fourth", "fourthb", "fifth"):
    pts, spec = history(name)
    assert pts == ref_pts, (name, [(a, b) for a, b in zip(pts, ref_pts) if a != b][:3])
    assert spec == ref_spec, name
    assert features(name) == ref_feat, name
print("wisdom: %d points and %d spectra the same to the bit in 6 runs" % (len(ref_pts), len(ref_spec)))
PYEOF
echo "daemon_fft_wisdom: OK"
