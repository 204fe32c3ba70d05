#!/bin/sh
# Bad configs, generated from the shipped etc/gearwatch.conf so that every documented key is
# covered: for each key a value of the wrong type, out of range (both ends), empty, a bogus
# word, an unknown key beside it, a duplicate, and its removal (accepted unless documented
# "required", then "missing required key"); plus unknown / duplicate sections, keys outside
# a section, syntax errors, overlong lines, binary garbage, a missing, a directory and an
# unreadable file. Each must exit 1 (not a signal, not a hang) with "FILE:LINE: ..." naming
# the key and the line. Runs the real gearwatch (and gearwatchd --check once it has one).
set -eu
build=${GW_BUILD:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 - "$build" "$tmp" etc/gearwatch.conf <<'PY'
import os, re, subprocess, sys
from concurrent.futures import ThreadPoolExecutor

build, tmp, shipped = sys.argv[1:4]
text = open(shipped).read().split("\n")
free_text = {"machine", "path", "device", "interface", "endpoint", "directory", "feature"}

# What each binary needs to load a config and nothing else.
# gearwatchd --check-config also opens the input, which these configs do not name: it is run
# on the cases that must be refused (the config is checked first) and not on the accepted ones.
runners = [[os.path.join(build, "gearwatch"), "kinematics", "--rpm", "890", "--config"]]
d = os.path.join(build, "gearwatchd")
try:
    h = subprocess.run([d, "--help"], capture_output=True, text=True, timeout=10)
    if "--check-config" in h.stdout + h.stderr:
        runners.append([d, "--check-config", "--config"])
except (OSError, subprocess.TimeoutExpired):
    pass

cases = 0
failures = []
# Bugs found here in code this test does not own, reported to its owner: the case still runs
# and is listed as XFAIL; once fixed it fails as XPASS so that the entry is removed.
known_bugs = {}
xfails = []


jobs = []
# Under ASan every process start costs ~10x: make sanitize runs the sample gearwatchd gets.
sanitize = bool(os.environ.get("GW_SANITIZE"))


def run(lines, want, label, path=None, daemon=True):
    """Queue a case: write lines to a file of its own, to be run by every binary (gearwatchd
    only when daemon is set: it shares the parser, a sample of the cases is enough); want:
    regex the first stderr line must match ('@' = the file), or None: must be accepted."""
    if sanitize and not daemon:
        return
    if path is None:
        path = os.path.join(tmp, f"case{len(jobs)}.conf")
        with open(path, "w") as f:
            f.write("\n".join(lines) if isinstance(lines, list) else lines)
    for r in runners:
        if "--check-config" in r and (want is None or not daemon):
            continue
        jobs.append((label, r, path, want))


def execute(job):
    label, r, path, want = job
    try:
        p = subprocess.run(r + [path], capture_output=True, text=True, timeout=10,
                           errors="replace")
    except subprocess.TimeoutExpired:
        return f"{label}: {r[0]} hangs"
    err = p.stderr.strip().split("\n")[0] if p.stderr.strip() else ""
    if p.returncode < 0 or p.returncode > 125:
        return f"{label}: {r[0]} died (status {p.returncode}): {err}"
    if want is None and p.returncode != 0:
        return f"{label}: rejected: {err}"
    if want is not None and p.returncode != 1:
        return f"{label}: exit {p.returncode} instead of 1 ({err or 'no message'})"
    if want is not None and not re.match(want.replace("@", re.escape(path)), err):
        return f"{label}: {os.path.basename(r[0])}: message '{err}' does not match '{want}'"
    return None


run(text, None, "shipped config")

# The key table of common/conf/config.c is the truth about types and ranges; the shipped file
# gives each documented key its place. Keys the file does not document get a section of
# their own appended (named sections with their required keys), so every key is covered.
src = open("common/conf/config.c").read()
sec_names = dict(re.findall(r'\[(SEC_\w+)\] = \{ "(\w+)", (true|false) \}', src) and
                 [(a, (b, c == "true")) for a, b, c in
                  re.findall(r'\[(SEC_\w+)\] = \{ "(\w+)", (true|false) \}', src)])
consts = {"INT_MAX": "2147483647"}
consts.update(re.findall(r"#define (GW_\w+) (\d+)", open("common/conf/config.h").read()))
enum_words = {}
for arr, words in re.findall(r"static const char \*const (\w+)\[\] = \{ (.*?), NULL \};", src):
    enum_words[arr] = re.findall(r'"(\w+)"', words)
enum_of = {}
for sec, key, arr in re.findall(r'\{ (SEC_\w+), "(\w+)", (\w+) \}', src):
    enum_of[(sec, key)] = enum_words.get(arr)


def split_top(s):
    out, depth, cur = [], 0, ""
    for ch in s:
        depth += ch == "("
        depth -= ch == ")"
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return out + [cur.strip()]


def num(expr):
    for k, v in consts.items():
        expr = expr.replace(k, v)
    return eval(expr, {})


table = []
body = src[src.index("static const struct key_desc keys[] = {"):]
for m in re.finditer(r"^\t\{ (SEC_.*) \},$", body[:body.index("\n};")], re.M):
    f = split_top(m.group(1))
    sec, named = sec_names[f[0]]
    table.append(dict(sec_id=f[0], sec=sec, named=named, key=f[1].strip('"'), type=f[2],
                      lo=num(f[5]), hi=num(f[6]), required=f[7] == "true",
                      words=enum_of.get((f[0], f[1].strip('"')))))
assert len(table) >= 20, f"only {len(table)} keys in common/conf/config.c"

# key = value lines of the shipped file, with their section and line (1-based)
placed, section, sec_line, documented_required = {}, None, {}, set()
for i, l in enumerate(text, 1):
    m = re.match(r"^\[([^\]]+)\]", l)
    if m:
        section = m.group(1)
        sec_line[section] = i
        continue
    m = re.match(r"^;\s+(\w+(?:, \w+)*)\s+required", l)
    if m:
        documented_required.update(m.group(1).split(", "))
    m = re.match(r"^(\w+)\s*=\s*(.*?)\s*$", l)
    if m and section:
        placed.setdefault((section.split(".")[0], m.group(1)), []).append((section, m.group(2), i))

valid_body = {"sensor": ["channel = 200", "sensitivity_mv_per_g = 1"],
              "alarm": ["feature = f", "alert = -5", "danger = 5"]}
undocumented = []


def good_value(k):
    if k["type"] in ("KEY_INT", "KEY_DOUBLE"):
        return str(k["lo"] if k["lo"] >= 0 or k["hi"] < 0 else 0)
    return {"KEY_BOOL": "true", "KEY_MEMBER": "ring", "KEY_SHAFT": "input",
            "KEY_CANID": "0x7F0", "KEY_STRING": "x"}.get(k["type"]) or k["words"][0]


def g(v):
    return repr(float(v)) if isinstance(v, float) else str(v)


required_seen = set()
shipped_sections = set(sec_line)
for k in table:
    key = k["key"]
    if (k["sec"], key) in placed:
        section, value, line = placed[(k["sec"], key)][0]
        base = list(text)
        head = sec_line[section]
    else:
        if not any(re.match(rf"^;\s+{key}\b", l) for l in text):
            undocumented.append(f"[{k['sec']}] {key}")
        section = k["sec"] + (".extra" if k["named"] else "")
        value = good_value(k)
        body_lines = [l for l in valid_body.get(k["sec"], []) if not l.startswith(key + " ")]
        if section in shipped_sections:  # documented section, undocumented key
            base = list(text)
            line = sec_line[section] + 1
            base.insert(line - 1, f"{key} = {value}")
            head = sec_line[section]
        else:
            base = text + [f"[{section}]"] + body_lines + [f"{key} = {value}"]
            line = len(base)
            head = line - 1 - len(body_lines)
        run(base, None, f"[{section}] {key} = {value} (undocumented, made up)")
    at = f"^@:{line}: "
    sec = re.escape(section)

    def with_value(v):
        t = list(base)
        t[line - 1] = f"{key} = {v}"
        return t

    t_ = k["type"]
    if t_ == "KEY_INT":
        wrong = ["1.5", "12abc", ""]
        out = [k["lo"] - 1, k["hi"] + 1, "99999999999999999999999"]
    elif t_ == "KEY_DOUBLE":
        wrong = ["1.5.2", "nan", "-inf", "1e999", ""]
        span = max(abs(k["lo"]), abs(k["hi"]), 1)
        out = [g(k["lo"] - span * 1e-3), g(k["hi"] + span * 1e-3)]
    elif t_ == "KEY_DLIST":
        wrong = ["1 x", "1,,nan", "1e999", ""]
        span = max(abs(k["lo"]), abs(k["hi"]), 1)
        out = [g(k["lo"] - span * 1e-3), g(k["hi"] + span * 1e-3), f"{g(k['lo'])} 1e300",
               " ".join([g(k["lo"])] * 20)]
    elif t_ == "KEY_CANID":
        wrong = ["1.5", "twelve", "-1", "0xZZ", ""]
        out = ["0x20000000", "0xFFFFFFFFFF"]
    elif t_ == "KEY_STRING":
        wrong, out = [], []
    else:  # words: enum, bool, member, shaft
        wrong = ["zz_bogus", value.upper() if value.upper() != value else value.lower(), ""]
        out = []
    for i, v in enumerate(wrong):
        run(with_value(v), at + rf"{key}: expected", f"[{section}] {key} = '{v}' ({t_})",
            daemon=i == 0)
    for i, v in enumerate(out):
        run(with_value(v), at + rf"{key}: .*(out of range|expected|at most)",
            f"[{section}] {key} = {v} (range [{k['lo']}, {k['hi']}])", daemon=i == 0)
    run(with_value("x" * 5000), at + rf"({key}: (longer than|expected)|line longer than)",
        f"[{section}] {key} = 5000 characters", daemon=False)
    t = list(base)
    t.insert(line, "bogus_key = 1")
    # the list of valid keys is cut at GW_ERR_MAX: the key need only be there when it fits
    run(t, daemon=False, want=rf"^@:{line + 1}: unknown key 'bogus_key' in \[{sec}\] \(valid: (.*{key}.*\)$|.{{300,}}$)",
        label=f"[{section}] unknown key")
    t = list(base)
    t.insert(line, f"{key} = {value}")
    run(t, rf"^@:{line + 1}: duplicate key '{key}' in \[{sec}\] \(first at line {line}\)",
        f"[{section}] duplicate {key}")
    t = list(base)
    del t[line - 1]
    if k["required"]:
        required_seen.add(key)
        run(t, rf"^@:{head}: \[{sec}\]: missing required key '{key}'",
            f"[{section}] without required {key}", daemon=False)
    else:
        run(t, None, f"[{section}] without optional {key} (its default)")
# the file's "required" marks and the table agree
table_required = {k["key"] for k in table if k["required"] and (k["sec"], k["key"]) in placed}
if documented_required != table_required:
    failures.append(f"etc/gearwatch.conf documents as required {sorted(documented_required)}, "
                    f"the parser requires {sorted(table_required)}")
keys = table
text = list(text)

# the file as a whole
n = len(text)
run(text + ["[bogus]"], rf"^@:{n + 1}: unknown section \[bogus\] \(valid: ", "unknown section")
run(text + ["[gearbox.x]"], rf"^@:{n + 1}: unknown section \[gearbox.x\]", "named unnamed section")
run(text + ["[sensor]"], rf"^@:{n + 1}: unknown section \[sensor\]", "unnamed named section")
run(text + ["[sensor.bad name!]", "channel = 9"], rf"^@:{n + 1}: sensor name 'bad name!'",
    "bad sensor name")
run(text + ["[gearbox]"], rf"^@:{n + 1}: duplicate section \[gearbox\] \(first at line {sec_line['gearbox']}\)",
    "duplicate section")
first_sensor = next(s for s in sec_line if s.startswith("sensor."))
run(text + [f"[{first_sensor}]"], rf"^@:{n + 1}: duplicate section \[{re.escape(first_sensor)}\]",
    "duplicate sensor")
run(["planets = 3"] + text, r"^@:1: key 'planets' outside any section", "key outside a section")
run(text + ["this is not ini"], rf"^@:{n + 1}: syntax error", "syntax error")
run(text + ["[gearbox"], rf"^@:{n + 1}: section header without '\]'", "unclosed header")
run(text + ["; " + "x" * 100000], rf"^@:{n + 1}: line longer than", "overlong comment")
run(text + ["[sensor.s%d]\nchannel = %d\nsensitivity_mv_per_g = 1" % (i, 100 + i) for i in range(40)],
    r"^@:\d+: too many sections", "too many sensors")
run(text + ["[sensor.extra]", "channel = 0", "sensitivity_mv_per_g = 1"],
    rf"^@:{n + 2}: \[sensor.extra\]: channel 0 is already used", "channel used twice")
run(bytes(range(256)).decode("latin-1") * 4, r"^@:\d+: ", "binary garbage")
with open(os.path.join(tmp, "nul.conf"), "wb") as f:
    f.write(b"[gearbox]\nplanets = 3\x00x\nbogus = 1\n")
run(None, r"^@:2: NUL byte in the line", "NUL byte in a line",
    path=os.path.join(tmp, "nul.conf"))

# files that cannot be read
run(None, r"^@: cannot open: no such file$", "missing file",
    path=os.path.join(tmp, "none.conf"))
os.mkdir(os.path.join(tmp, "dir.conf"))
run(None, r"^@: cannot open: is a directory$", "a directory", path=os.path.join(tmp, "dir.conf"))
locked = os.path.join(tmp, "locked.conf")
with open(locked, "w") as f:
    f.write("\n".join(text))
os.chmod(locked, 0)
os.chmod(tmp, 0o755)
if os.geteuid() != 0:
    run(None, r"^@: cannot open: permission denied$", "unreadable file", path=locked)
else:
    # root reads anything: drop to nobody for this case
    for r in runners:
        cases += 1
        p = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] + r + [locked],
                           capture_output=True, text=True, timeout=10)
        if p.returncode != 1 or not p.stderr.startswith(f"{locked}: cannot open: permission denied\n"):
            failures.append(f"unreadable file: exit {p.returncode}: {p.stderr.strip()}")

with ThreadPoolExecutor(max_workers=2) as pool:
    results = list(pool.map(execute, jobs))
by_label = {}
for (label, _, _, _), res in zip(jobs, results):
    by_label.setdefault(label, []).append(res)
for label, res in by_label.items():
    bad = [r for r in res if r]
    if label in known_bugs:
        if bad:
            xfails.extend(bad)
        else:
            failures.append(f"{label}: XPASS, remove it from known_bugs")
    else:
        failures.extend(bad)
cases += len(jobs)

if undocumented:
    print(f"note: {len(undocumented)} keys of common/conf/config.c are not documented in {shipped}: "
          + ", ".join(undocumented))
print(f"{cases} bad configs tried over {len(keys)} keys, required {sorted(required_seen)}, "
      f"binaries: {', '.join(os.path.basename(r[0]) for r in runners)}")
for f in xfails:
    print("XFAIL (known bug):", f)
for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
PY
echo ok
