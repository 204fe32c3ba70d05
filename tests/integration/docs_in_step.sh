#!/bin/sh
# The documentation follows the code: every key of common/conf/config.c's keys[] table is in
# gearwatch.conf(5) under its section and in the shipped etc/gearwatch.conf (a "key =" line
# with its default for single sections, at least a comment for [sensor.NAME], [alarm.NAME]);
# every command of tools/gearwatch.c's table is in gearwatch(1) and in `gearwatch --help`;
# every long option a --help prints (gearwatch CMD, gearwatchd) is in its man page (a
# command's own --help is in the SYNOPSIS once for all); the three
# man pages render without groff warnings.
set -eu
build=${GW_BUILD:-build}
gw="$build/gearwatch"
gwd="$build/gearwatchd"
top=$(cd "$(dirname "$0")/../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0

"$gw" --help > "$tmp/help.gearwatch"
"$gwd" --help > "$tmp/help.gearwatchd"
for cmd in $(sed -n 's/^[[:space:]]*{ *"\([a-z_-]*\)", *".*", *gw_cmd_[a-z_]* *},.*/\1/p' \
	"$top/tools/gearwatch.c"); do
	"$gw" "$cmd" --help > "$tmp/help.$cmd" || { echo "FAIL: gearwatch $cmd --help exits non-zero"; status=1; }
done

/usr/bin/python3 - "$top" "$tmp" <<'PY' || status=1
import os, re, sys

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
man1_cmds = {}
for m in re.finditer(r'^\.SS "?([a-z_-]+)"?\s*$(.*?)(?=^\.S[SH]|\Z)', man1, re.M | re.S):
    man1_cmds[m.group(1)] = m.group(2).replace("\\-", "-")
with open(os.path.join(tmp, "help.gearwatch"), encoding="utf-8") as f:
    listed = {l.split()[0] for l in f if l.startswith("  ") and l.strip()}
for c in commands:
    if c not in man1_cmds:
        errors.append(f"man/gearwatch.1: no .SS {c} for command '{c}'")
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

for e in errors:
    print("FAIL:", e)
print(f"checked {len(keys)} keys in {len(sections)} sections, {len(commands)} commands")
sys.exit(1 if errors else 0)
PY

for page in man/gearwatch.1 man/gearwatch.conf.5 man/gearwatchd.8; do
	if ! groff -man -Tutf8 -ww -z "$top/$page" > "$tmp/groff.out" 2>&1 || [ -s "$tmp/groff.out" ]; then
		echo "FAIL: groff warns on $page:"
		cat "$tmp/groff.out"
		status=1
	fi
done
[ "$status" -eq 0 ] && echo "docs in step"
exit "$status"
