#!/usr/bin/python3
"""Golden outputs for tests/integration/golden_replay.sh (tests/data/README).

  golden.py record replay|analyze GOT CHK
      write CHK from GOT: for a replay (GOT: lib/collect.py's JSON lines) the features and
      alarm messages, one {"topic", "msg"} per line; for analyze (GOT: the JSON document of
      `gearwatch analyze --json`) that document on one line. Fields of EXCLUDED are left out.
  golden.py compare NAME replay|analyze CHK GOT [--rtol R]
      compare GOT with CHK field by field: strings, integers, booleans and null exactly, and
      of the same JSON type; floating point within the relative tolerance R (default RTOL;
      $GW_GOLDEN_RTOL, for measuring). Every difference is printed with the fixture, the
      message index, the topic, the field path (JSON pointer), expected and got; exit 1 if
      there is one. On success one line with the worst relative difference seen, and where.
"""
import argparse
import json
import os
import sys

# The relative tolerance of floating point fields: the smallest that every build of the
# suite passes, measured with `tests/data/make-fixtures --measure build build/clang
# build/sanitize` (tests/data/README has the figures). gearwatchd prints reals with 10
# significant digits and `gearwatch analyze` with 8; the gcc -O2, clang -O2 and gcc -O1
# ASan+UBSan builds of Debian 12 (plain x86-64, no FMA contraction, FFTW_ESTIMATE plans)
# print every one of them alike, so the comparison is exact. A build that computes otherwise
# (-march with FMA: up to 2.6e-7 in the replays, 2.4e-6 in analyze's near-zero sideband
# amplitudes) needs its own measured tolerance here, not a guess.
RTOL = 0.0

# Fields that change from run to run, left out of the .chk and of the comparison wherever
# they occur in a message:
EXCLUDED = {
    "wall_time",       # the wall clock of the publication
    "wall_time_ms",    # the same in milliseconds
    "latency_ms",      # features: how long the analysis of the block took
    "recv_s",          # lib/collect.py: when the subscriber received the message
    "time_ms",         # when it was measured: a replay dates it from the file's time
}
# No path under the test's temporary directory reaches a compared message: golden.conf turns
# the event capture off (alarm "capture" is then null) and the status messages, which name the
# event log, are not compared. `gearwatch analyze` names the recording and its sidecar as given
# on its command line (tests/data/NAME.wav, the same in every run).

COMPARED_TOPICS = ("features.", "alarm.")
MAX_REPORTED = 40


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in EXCLUDED}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def load_got(kind, path):
    """The compared messages of a run, in order: a list of (topic, msg)."""
    if kind == "analyze":
        with open(path) as f:
            return [("analyze", strip(json.load(f)))]
    return [(m["topic"], strip(m["msg"])) for m in json_lines(path)
            if m["topic"].startswith(COMPARED_TOPICS)]


def json_lines(path):
    """Every line of path as JSON; a line that is not ends the run with its place."""
    with open(path) as f:
        for n, line in enumerate(f, 1):
            try:
                yield json.loads(line)
            except ValueError as e:
                sys.exit("%s:%d: not a JSON line: %s" % (path, n, e))


def load_chk(path):
    return [(m["topic"], m["msg"]) for m in json_lines(path)]


def jtype(v):
    # bool before int: in Python a bool is an int
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "string"
    if v is None:
        return "null"
    if isinstance(v, list):
        return "array"
    return "object"


def pointer(parts):
    return "/" + "/".join(str(p).replace("~", "~0").replace("/", "~1") for p in parts)


def show(v):
    s = json.dumps(v)
    return s if len(s) <= 80 else s[:77] + "..."


class Comparison:
    def __init__(self, rtol):
        self.rtol = rtol
        self.diffs = []
        self.fields = 0
        self.floats = 0
        self.worst = (0.0, None)

    def differ(self, where, path, text):
        self.diffs.append("%s %s: %s" % (where, pointer(path), text))

    def value(self, where, path, want, got):
        tw, tg = jtype(want), jtype(got)
        if tw != tg:
            self.differ(where, path, "expected %s %s, got %s %s" % (tw, show(want), tg, show(got)))
            return
        if tw == "object":
            for k in want:
                if k not in got:
                    self.differ(where, path + [k], "missing (expected %s)" % show(want[k]))
                else:
                    self.value(where, path + [k], want[k], got[k])
            for k in got:
                if k not in want:
                    self.differ(where, path + [k], "unexpected field (got %s)" % show(got[k]))
            return
        if tw == "array":
            if len(want) != len(got):
                self.differ(where, path, "%d items, expected %d" % (len(got), len(want)))
            for i, (w, g) in enumerate(zip(want, got)):
                self.value(where, path + [i], w, g)
            return
        self.fields += 1
        if tw == "float":
            self.floats += 1
            if want == got:
                return
            rel = abs(want - got) / max(abs(want), abs(got))
            if rel > self.worst[0]:
                self.worst = (rel, "%s %s (expected %r, got %r)"
                              % (where, pointer(path), want, got))
            if rel > self.rtol:
                self.differ(where, path, "expected %r, got %r (relative difference %.3g > %g)"
                            % (want, got, rel, self.rtol))
        elif want != got:
            self.differ(where, path, "expected %s, got %s" % (show(want), show(got)))


def compare(name, chk, got, rtol):
    c = Comparison(rtol)
    for i in range(max(len(chk), len(got))):
        if i >= len(got):
            c.diffs.append("%s: message %d (%s): missing: %d messages received, %d expected"
                           % (name, i, chk[i][0], len(got), len(chk)))
            continue
        if i >= len(chk):
            c.diffs.append("%s: message %d (%s): unexpected: %d messages received, %d expected"
                           % (name, i, got[i][0], len(got), len(chk)))
            continue
        where = "%s: message %d (%s)" % (name, i, chk[i][0])
        if chk[i][0] != got[i][0]:
            c.diffs.append("%s: topic %s received instead" % (where, got[i][0]))
            continue
        c.value(where, [], chk[i][1], got[i][1])
    return c


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("kind", choices=("replay", "analyze"))
    r.add_argument("got")
    r.add_argument("chk")
    m = sub.add_parser("compare")
    m.add_argument("name")
    m.add_argument("kind", choices=("replay", "analyze"))
    m.add_argument("chk")
    m.add_argument("got")
    m.add_argument("--rtol", type=float,
                   default=float(os.environ.get("GW_GOLDEN_RTOL") or RTOL))
    o = ap.parse_args()
    if o.cmd == "record":
        msgs = load_got(o.kind, o.got)
        if not msgs:
            sys.exit("golden.py: %s holds no message to record" % o.got)
        with open(o.chk + ".tmp", "w") as f:
            for topic, msg in msgs:
                f.write(json.dumps({"topic": topic, "msg": msg}, separators=(",", ":")) + "\n")
        os.replace(o.chk + ".tmp", o.chk)
        print("wrote %s: %d messages" % (o.chk, len(msgs)))
        return 0
    c = compare(o.name, load_chk(o.chk), load_got(o.kind, o.got), o.rtol)
    for d in c.diffs[:MAX_REPORTED]:
        print(d)
    if len(c.diffs) > MAX_REPORTED:
        print("%s: and %d more differences" % (o.name, len(c.diffs) - MAX_REPORTED))
    if c.diffs:
        print("%s: %d difference%s from %s"
              % (o.name, len(c.diffs), "" if len(c.diffs) == 1 else "s", o.chk))
        return 1
    print("%s: %s, %d fields (%d floating point) as in %s; worst relative difference %.3g%s"
          % (o.name, o.kind, c.fields, c.floats, o.chk, c.worst[0],
             " at " + c.worst[1] if c.worst[1] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
