#!/bin/sh
# The documentation follows the code:
#  - every key of common/conf/config.c's keys[] table is in gearwatch.conf(5) under its section
#    and in the shipped etc/gearwatch.conf (a "key =" line with its default for single
#    sections, at least a comment for [sensor.NAME], [alarm.NAME]);
#  - every command of tools/gearwatch.c's table has its .SS under COMMANDS in gearwatch(1)
#    and is in `gearwatch --help`; every long option a --help prints (gearwatch CMD,
#    gearwatchd) is in its man page (a command's own --help is in the SYNOPSIS once for all);
#  - every field name a real replay's features, levels, alarm and status messages and its
#    event log records carry (the object keys at every level, except the feature names
#    inside "features" and the level names inside "levels", which the analysis lists) is in
#    gearwatch-messages(7);
#  - the four man pages render without groff warnings;
#  - README.md has at most 300 lines and a Quick start section;
#  - every relative link of README.md and docs/*.md points at a file of the tree (and, for a
#    Markdown file with #anchor, at one of its headings);
#  - no tracked file cites the old notes file (see NOTES_EXCEPTIONS below).
# GW_DOCS_SKIP_REPLAY=1 leaves out the replay (the message fields).
. tests/integration/lib/common.sh
gw=$GW
gwd=$GWD
top=$(pwd)
status=0

"$gw" --help > "$tmp/help.gearwatch"
"$gwd" --help > "$tmp/help.gearwatchd"
for cmd in $(sed -n 's/^[[:space:]]*{ *"\([a-z_-]*\)", *".*", *gw_cmd_[a-z_]* *},.*/\1/p' \
	"$top/tools/gearwatch.c"); do
	"$gw" "$cmd" --help > "$tmp/help.$cmd" || { echo "FAIL: gearwatch $cmd --help exits non-zero"; status=1; }
done

# A short replay whose messages carry every field a diagnosis run has: a learned baseline,
# the model's signatures, a plain and an over_baseline threshold rule, captures.
: >"$tmp/messages.jsonl"
if [ -z "${GW_DOCS_SKIP_REPLAY:-}" ]; then
	sim() { # sim OUT SEED CONDITION [options]
		o=$1 seed=$2 cond=$3
		shift 3
		"$gw" simulate -c "$top/etc/gearwatch.conf" -p steady:890 -d 20 -r 4096 -n 0.1 \
			-s "$seed" -C "$cond" "$@" -o "$o" >/dev/null 2>&1 || { echo "FAIL: simulate $o"; status=1; }
	}
	sim "$tmp/h1.wav" 101 healthy
	sim "$tmp/h2.wav" 102 healthy
	sim "$tmp/spall.wav" 202 spall --spall-severity 0.3
	printf '[analysis]\nblock_carrier_revs = 8\n' >"$tmp/learn.conf"
	"$gw" baseline learn -c "$tmp/learn.conf" "$tmp/h1.wav" "$tmp/h2.wav" -o "$tmp/baseline.json" \
		2>/dev/null || { echo "FAIL: baseline learn"; status=1; }
	replay_conf "$tmp/replay.conf" "$tmp/spall.wav" "[baseline]" "path = $tmp/baseline.json" \
		"[signatures]" "path = $top/etc/signatures.json" "[alarm.planet_db]" \
		"feature = ring_a.sb_planet_db" "alert = 6" "danger = 12" "over_baseline = true"
	conf_set "$tmp/replay.conf" daemon machine docs
	"$gw" subscribe "ipc://$tmp/pub.sock" --json --until-final --timeout 60 \
		>"$tmp/messages.jsonl" 2>"$tmp/subscribe.err" &
	sub=$!
	timeout 60 "$gwd" --config "$tmp/replay.conf" 2>"$tmp/gearwatchd.err" ||
		{ echo "FAIL: gearwatchd on the replay: $(cat "$tmp/gearwatchd.err")"; status=1; }
	wait "$sub" || { echo "FAIL: gearwatch subscribe: $(cat "$tmp/subscribe.err")"; status=1; }
	cp "$tmp/state/events.jsonl" "$tmp/events.jsonl" 2>/dev/null || : >"$tmp/events.jsonl"
fi

/usr/bin/python3 - "$top" "$tmp" <<'PY' || status=1
import json, os, re, subprocess, sys

top, tmp = sys.argv[1], sys.argv[2]
errors = []

def read(rel):
    with open(os.path.join(top, rel), encoding="utf-8") as f:
        return f.read()

# --- the configuration tables of common/conf/config.c
src = read("common/conf/config.c")
sections = dict(re.findall(r'\[(SEC_[A-Z_]+)\]\s*=\s*\{\s*"([a-z_]+)",\s*(?:true|false)\s*\}', src))
named = {n for s, n in re.findall(r'\[(SEC_[A-Z_]+)\]\s*=\s*\{\s*"([a-z_]+)",\s*true\s*\}', src)}
table = src[src.index("static const struct key_desc keys[]"):]
table = table[:table.index("\n};")]
keys = re.findall(r'\{\s*(SEC_[A-Z_]+),\s*"([a-z0-9_]+)"', table)
if len(sections) < 10 or len(keys) < 80:
    errors.append(f"common/conf/config.c: parsed only {len(sections)} sections and {len(keys)} keys; "
                  "has the table's layout changed?")
for sec_id, _ in keys:
    if sec_id not in sections:
        errors.append(f"common/conf/config.c: key table uses {sec_id}, which sections[] lacks")

def words(text):
    return set(re.findall(r"[A-Za-z0-9_]+", text.replace("\\-", "-").replace("\\fB", " ")
                          .replace("\\fR", " ").replace("\\fI", " ")))

# --- gearwatch.conf(5): the keys of a section are named in bold (.B/.BR) within its .SH
man5 = read("man/gearwatch.conf.5")
man5_sections = {}
for m in re.finditer(r'^\.SH "?\[([a-z_]+)(\.NAME)?\]"?\s*$(.*?)(?=^\.SH|\Z)', man5, re.M | re.S):
    bold = "\n".join(l for l in m.group(3).splitlines() if l.startswith((".B ", ".BR ", ".TP")))
    man5_sections[m.group(1)] = words(bold)
for sec_id, name in sections.items():
    if name not in man5_sections:
        errors.append(f"man/gearwatch.conf.5: no section .SH [{name}{'.NAME' if name in named else ''}]")
for sec_id, key in keys:
    name = sections.get(sec_id)
    if name in man5_sections and key not in man5_sections[name]:
        errors.append(f"man/gearwatch.conf.5: [{name}] does not document key '{key}'")

# --- etc/gearwatch.conf: per section instance, the comment block above its header and its body
conf = read("etc/gearwatch.conf").splitlines()
headers = [i for i, l in enumerate(conf) if re.match(r"\s*\[[^]]+\]", l)]
shipped = {}   # section -> {"set": keys with a value line, "mentioned": words in its comments}
for n, i in enumerate(headers):
    name = re.match(r"\s*\[([a-z_]+)", conf[i]).group(1)
    end = headers[n + 1] if n + 1 < len(headers) else len(conf)
    start = i
    while start > 0 and (conf[start - 1].lstrip().startswith((";", "#")) or not conf[start - 1].strip()):
        start -= 1
    entry = shipped.setdefault(name, {"set": set(), "mentioned": set()})
    for l in conf[start:end]:
        s = l.strip()
        if s.startswith((";", "#")):
            entry["mentioned"] |= words(s)
        elif "=" in s:
            entry["set"].add(s.split("=", 1)[0].strip())
for sec_id, key in keys:
    name = sections.get(sec_id)
    if name not in shipped:
        errors.append(f"etc/gearwatch.conf: no [{name}{'.NAME' if name in named else ''}] section")
    elif name in named:
        if key not in shipped[name]["set"] and key not in shipped[name]["mentioned"]:
            errors.append(f"etc/gearwatch.conf: [{name}.NAME] key '{key}' is neither set nor described")
    elif key not in shipped[name]["set"]:
        errors.append(f"etc/gearwatch.conf: [{name}] has no '{key} = DEFAULT' line")

# --- commands: gearwatch(1) has a .SS per command and --help lists it
commands = re.findall(r'^\s*\{\s*"([a-z_-]+)",\s*".*",\s*gw_cmd_[a-z_]+\s*\},', read("tools/gearwatch.c"), re.M)
if len(commands) < 2:
    errors.append("tools/gearwatch.c: parsed fewer than 2 commands; has the table's layout changed?")
man1 = read("man/gearwatch.1")
cm = re.search(r'^\.SH "?COMMANDS"?\s*$(.*?)(?=^\.SH|\Z)', man1, re.M | re.S)
if not cm:
    errors.append("man/gearwatch.1: no .SH COMMANDS section")
man1_cmds = {}
for m in re.finditer(r'^\.SS "?([a-z_-]+)"?\s*$(.*?)(?=^\.S[SH]|\Z)', cm.group(1) if cm else "",
                     re.M | re.S):
    man1_cmds[m.group(1)] = m.group(2).replace("\\-", "-")
elsewhere = {m.group(1) for m in re.finditer(r'^\.SS "?([a-z_-]+)"?\s*$', man1, re.M)} - set(man1_cmds)
with open(os.path.join(tmp, "help.gearwatch"), encoding="utf-8") as f:
    listed = {l.split()[0] for l in f if l.startswith("  ") and l.strip()}
for c in commands:
    if c not in man1_cmds:
        where = " (its .SS is outside COMMANDS)" if c in elsewhere else ""
        errors.append(f"man/gearwatch.1: no .SS {c} under COMMANDS for command '{c}'{where}")
    if c not in listed:
        errors.append(f"gearwatch --help does not list command '{c}'")
    p = os.path.join(tmp, "help." + c)
    if c in man1_cmds and os.path.exists(p):
        with open(p, encoding="utf-8") as f:
            for opt in sorted(set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", f.read())) - {"--help"}):
                if not re.search(re.escape(opt) + r"(?![a-z-])", man1_cmds[c]):
                    errors.append(f"man/gearwatch.1: {c} lacks option {opt} of 'gearwatch {c} --help'")

man8 = read("man/gearwatchd.8").replace("\\-", "-")
with open(os.path.join(tmp, "help.gearwatchd"), encoding="utf-8") as f:
    for opt in sorted(set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", f.read()))):
        if not re.search(re.escape(opt) + r"(?![a-z-])", man8):
            errors.append(f"man/gearwatchd.8 lacks option {opt} of 'gearwatchd --help'")

# --- gearwatch-messages(7): every field of the replay's messages and event log records
man7 = read("man/gearwatch-messages.7").replace("\\-", "-")
bold7 = set()
for line in man7.splitlines():
    if re.match(r"\.(B|BR|RB|BI|IB|TP)\b", line):
        bold7 |= words(line.split(None, 1)[1] if " " in line else "")
for seg in re.findall(r"\\fB(.*?)\\f[RIP]", man7):
    bold7 |= words(seg)

def fields(obj, path, out):
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.setdefault(k, path + k)
            # the analysis' feature and level names, listed by theory.md §5
            if k not in ("features", "levels"):
                fields(v, path + k + ".", out)
    elif isinstance(obj, list):
        for v in obj:
            fields(v, path, out)

seen = {}
n_msgs = {}
for name in ("messages.jsonl", "events.jsonl"):
    p = os.path.join(tmp, name)
    if not os.path.exists(p):
        continue
    with open(p, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                m = json.loads(line)
            except ValueError:
                errors.append(f"{name}: not JSON: {line[:80]}")
                continue
            kind = (m.get("topic") or "event:" + str(m.get("event"))).split(".")[0]
            n_msgs[kind] = n_msgs.get(kind, 0) + 1
            fields(m, kind + ":", seen)
if not os.environ.get("GW_DOCS_SKIP_REPLAY"):
    for kind in ("features", "levels", "alarm", "status", "event:start", "event:stop"):
        if not n_msgs.get(kind):
            errors.append(f"the replay gave no {kind} message; cannot check gearwatch-messages(7)")
for k, where in sorted(seen.items()):
    if k not in bold7:
        errors.append(f"man/gearwatch-messages.7 does not name field '{k}' (in {where})")

# --- README.md: short, with a Quick start
readme = read("README.md")
if len(readme.splitlines()) > 300:
    errors.append(f"README.md has {len(readme.splitlines())} lines; at most 300 (the rest "
                  "belongs in docs/ and the man pages)")
if not re.search(r"^#+\s*Quick start\s*$", readme, re.M | re.I):
    errors.append("README.md has no Quick start section")

# --- relative links of README.md and docs/*.md
def slug(heading):
    h = re.sub(r"[`*_\[\]()]", "", heading.strip()).lower()
    h = re.sub(r"[^\w\- ]", "", h)
    return h.replace(" ", "-")

def anchors(path):
    with open(path, encoding="utf-8") as f:
        text = re.sub(r"^```.*?^```", "", f.read(), flags=re.M | re.S)
    return {slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*?)\s*#*\s*$", text, re.M)}

mds = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(top, "docs"))
                             if f.endswith(".md"))
n_links = 0
for md in mds:
    text = re.sub(r"^```.*?^```", "", read(md), flags=re.M | re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):
            continue                      # http:, https:, mailto: ...
        n_links += 1
        path, _, frag = target.partition("#")
        dest = os.path.normpath(os.path.join(top, os.path.dirname(md), path)) if path else \
            os.path.join(top, md)
        if not dest.startswith(top + os.sep) or not os.path.exists(dest):
            errors.append(f"{md}: link ({target}) points at no file of the tree")
        elif frag and dest.endswith(".md") and frag not in anchors(dest):
            errors.append(f"{md}: link ({target}): {os.path.relpath(dest, top)} has no heading "
                          f"#{frag}")

# --- no tracked file cites the notes the project was built on: the theory is docs/theory.md.
# NOTES_EXCEPTIONS lists the files not yet converted (code owned elsewhere); remove the list
# (make it empty) once they cite docs/theory.md, and the check covers every file.
notes = "DOMAIN" + ".md"
NOTES_EXCEPTIONS = set()
try:
    tracked = subprocess.run(["git", "-C", top, "ls-files", "-z"], capture_output=True,
                             check=True).stdout.decode().split("\0")
except (OSError, subprocess.CalledProcessError):
    tracked = [os.path.relpath(os.path.join(d, f), top) for d, _, fs in os.walk(top)
               if "/.git" not in d and "/build" not in d for f in fs]
n_cite = 0
for rel in filter(None, tracked):
    p = os.path.join(top, rel)
    try:
        with open(p, encoding="utf-8", errors="replace") as f:
            if notes not in f.read():
                continue
    except OSError:
        continue
    if rel in NOTES_EXCEPTIONS:
        n_cite += 1
        continue
    errors.append(f"{rel} cites {notes}, which is not part of the repository: cite "
                  "docs/theory.md (its sections keep the same numbers)")

for e in errors:
    print("FAIL:", e)
print(f"checked {len(keys)} keys in {len(sections)} sections, {len(commands)} commands, "
      f"{len(seen)} message fields of {sum(n_msgs.values())} messages, {n_links} links in "
      f"{len(mds)} documents ({n_cite} files still citing the old notes, listed as exceptions)")
sys.exit(1 if errors else 0)
PY

for page in man/gearwatch.1 man/gearwatch.conf.5 man/gearwatchd.8 man/gearwatch-messages.7; do
	if ! groff -man -Tutf8 -ww -z "$top/$page" > "$tmp/groff.out" 2>&1 || [ -s "$tmp/groff.out" ]; then
		echo "FAIL: groff warns on $page:"
		cat "$tmp/groff.out"
		status=1
	fi
done
[ "$status" -eq 0 ] && echo "docs in step"
exit "$status"
