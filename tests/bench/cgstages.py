"""Where gearwatchd's instructions go, by stage of the pipeline, from a callgrind profile.

usage: /usr/bin/python3 cgstages.py CALLGRIND_OUT CPU_S FRAMES CHANNELS

CALLGRIND_OUT was written with --separate-callers=N --compress-strings=no --compress-pos=no,
so that every function context is named 'function'caller'caller...' (innermost first). The
self cost of each context goes to the stage of the innermost function on its chain that
belongs to a stage (a library function such as FFTW's, malloc or memcpy has none: it is
charged to whoever called it, so an FFT of the envelope counts as envelope). CPU_S is the CPU
time of the same replay run natively (not under valgrind): the time column shares it out in
proportion to the instructions, which is an estimate (code of low IPC, such as a chain of
dependent multiplications, takes more time per instruction than the FFT's vector code).
FRAMES is the number of frames the replay carried, CHANNELS the channels per frame.
"""
import re
import sys

# (stage, [(file regex, function regex)]): the first stage with a match wins, so the more
# specific rows come first.
STAGES = [
    ("start-up (config, FFT plans, signatures, history open)",
     [(r"", r"^(gw_\w+_new(_for)?|gw_config_\w+|pipeline_build|gw_signature\w*|gw_baseline_load"
            r"|fftw_plan\w*|gw_history_open\w*|main|fill_table|fill_shared"
            r"|wisdom_load|wisdom_save|gw_fftwisdom_\w+|fftwf?_(import|export)_wisdom\w*)$")]),
    ("reading and converting (file -> float volts, ring)",
     [(r"common/io/(recording|sidecar|sample_convert)\.c|daemon/(source\w*|acquire|ring)\.c",
       r""),
      (r"", r"^(sf_|psf_|pcm_|wav_|flac_|host_read|header_read|float32_)")]),
    ("tacho (pulses, angle curve; the analysis' and the levels' trackers)",
     [(r"common/dsp/tacho\.c", r"")]),
    ("vibration tracker (heterodyne, phase, ridge FFTs: the tacholess fallback)",
     [(r"common/dsp/tacholess\.c", r"")]),
    ("half-band cascade (decimation to 1/2 ... 1/256)",
     [(r"common/dsp/cot\.c", r"^(cascade|halfband|mirror_store|gw_cot_push)$")]),
    ("sinc interpolation (order tracking kernel)",
     [(r"common/dsp/cot\.c", r"")]),
    ("envelope (band-pass, Hilbert, envelope spectrum)",
     [(r"common/dsp/ospec\.c", r"^gw_ospec_envelope$")]),
    ("FFTs and spectra (block order spectra, 16384-sample velocity frames)",
     [(r"common/dsp/ospec\.c", r""), (r"common/dsp/analysis\.c", r"^velocity_frame$")]),
    ("TSA (averages, regular/residual/difference, planets)",
     [(r"common/dsp/tsa\.c", r"")]),
    ("metrics (moments, gear metrics, sideband families)",
     [(r"common/dsp/metrics\.c", r""), (r"common/dsp/analysis\.c", r"^consume$")]),
    ("levels every second (moments, velocity band filters)",
     [(r"common/dsp/levels\.c", r"")]),
    ("analysis glue (angle samples into blocks, features)",
     [(r"common/dsp/analysis\.c", r""), (r"daemon/process\.c", r"")]),
    ("JSON (building and serialising messages)",
     [(r"", r"^json_|^jansson_|^dump_|^do_dump$|^hashtable_|^strbuffer_")]),
    ("publishing (queue, publisher thread, ZeroMQ)",
     [(r"daemon/publish\.c", r""), (r"", r"^zmq_|zmq::")]),
    ("history (SQLite writer thread)",
     [(r"daemon/history\.c|common/io/history\.c", r""), (r"", r"^sqlite3")]),
    ("diagnosis, alarms, capture ring, event log",
     [(r"daemon/(monitor|alarm|featref|capture|eventlog)\.c|common/diag/", r"")]),
    ("service (main loop, messages, status)",
     [(r"daemon/|common/", r"")]),
]
OTHER = "other (libraries, dynamic loader, kernel entry)"


def parse(path):
    """self cost per context, and the source file of every context and innermost name"""
    self_cost, file_of = {}, {}
    fl = fn = None
    skip_next = False
    with open(path, errors="replace") as f:
        for line in f:
            if line.startswith("fl=") or line.startswith("fi=") or line.startswith("fe="):
                fl = line[3:].strip()
                continue
            if line.startswith("fn="):
                fn = line[3:].strip()
                file_of.setdefault(fn, fl)
                file_of.setdefault(fn.split("'")[0], fl)
                continue
            if line.startswith("calls="):
                skip_next = True
                continue
            if not line[:1].isdigit() and not line[:1] in "+-*":
                continue
            parts = line.split()
            if len(parts) < 2:
                continue
            if skip_next:          # the inclusive cost of the call just named
                skip_next = False
                continue
            self_cost[fn] = self_cost.get(fn, 0) + int(parts[1])
    return self_cost, file_of


def compile_rules():
    return [(name, [(re.compile(fr), re.compile(nr)) for fr, nr in rules])
            for name, rules in STAGES]


def stage_of(chain, file_of, rules, memo):
    key = chain
    if key in memo:
        return memo[key]
    result = OTHER
    names = chain.split("'")
    for k, name in enumerate(names):
        # the caller's own context (the rest of the chain) names its file; a static
        # function's name alone may be shared by several files
        fl = file_of.get("'".join(names[k:])) or file_of.get(name, "") or ""
        for stage, pats in rules:
            if any(fr.search(fl) and nr.search(name) for fr, nr in pats):
                result = stage
                break
        if result != OTHER:
            break
    memo[key] = result
    return result


def main():
    path, cpu_s, frames, channels = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    self_cost, file_of = parse(path)
    rules = compile_rules()
    memo, per = {}, {}
    for ctx, c in self_cost.items():
        s = stage_of(ctx, file_of, rules, memo)
        per[s] = per.get(s, 0) + c
    total = sum(per.values())
    order = [s for s, _ in STAGES] + [OTHER]
    ns_frame = cpu_s * 1e9 / frames
    print("  %-72s %8s %6s %9s %9s" % ("stage", "Ir/frame", "Ir %", "ns/frame", "ns/sample"))
    for s in order:
        c = per.get(s, 0)
        if not c:
            continue
        share = c / total
        print("  %-72s %8.1f %5.1f%% %9.1f %9.2f"
              % (s, c / frames, 100 * share, share * ns_frame, share * ns_frame / channels))
    print("  %-72s %8.1f %5.1f%% %9.1f %9.2f"
          % ("total", total / frames, 100.0, ns_frame, ns_frame / channels))


if __name__ == "__main__":
    main()
