#!/usr/bin/env node
// Print the alarms gearwatchd publishes: a minimal dashboard client in Node.js.
//
//   node alarms.js [ENDPOINT] [--machine NAME] [--count N] [--timeout S] [--changes]
//
// ENDPOINT defaults to tcp://127.0.0.1:5790 (the shipped [publish] endpoint). Every message
// is two frames, [topic, JSON]; the topics are alarm.<machine>, features.<machine> and
// status.<machine> (README "gearwatchd"). One line per alarm message, as alarms.py prints:
//
//   2026-12-14T23:40:00.123Z rig1 danger (was ok) ring_a.kurtosis=7.1 [alert 4, danger 6]
//
// Needs the `zeromq` npm package (v6): `npm ci` in this directory installs the version that
// package-lock.json pins, with its prebuilt binary for Linux x64/arm64 (no compiler needed).
"use strict";
const zmq = require("zeromq");

function parseArgs(argv) {
  const a = { endpoint: "tcp://127.0.0.1:5790", machine: "", count: 0, timeout: 0, changes: false };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    if (k === "--machine") a.machine = argv[++i];
    else if (k === "--count") a.count = Number(argv[++i]);
    else if (k === "--timeout") a.timeout = Number(argv[++i]);
    else if (k === "--changes") a.changes = true;
    else if (k === "-h" || k === "--help") {
      console.log("usage: node alarms.js [ENDPOINT] [--machine NAME] [--count N] [--timeout S] [--changes]");
      process.exit(0);
    } else if (k.startsWith("-")) {
      console.error(`alarms.js: unknown option ${k}`);
      process.exit(2);
    } else a.endpoint = k;
  }
  return a;
}

function fmtNum(v) {
  return typeof v === "number" ? Number(v.toPrecision(4)).toString() : String(v);
}

function describe(msg) {
  const rules = (msg.rules || [])
    .filter((r) => r.level === "alert" || r.level === "danger")
    .map((r) => `${r.feature}=${fmtNum(r.value)}${r.over_baseline ? " dB over baseline" : ""}` +
                ` [alert ${r.alert}, danger ${r.danger}]`);
  const change = msg.change ? ` (was ${msg.previous})` : "";
  return `${msg.wall_time} ${msg.machine} ${msg.state}${change} ${rules.join("; ") || "-"}`;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const sock = new zmq.Subscriber();
  sock.connect(args.endpoint);
  sock.subscribe("alarm." + args.machine);
  let seen = 0;
  if (args.timeout > 0) {
    setTimeout(() => {
      console.error(`no alarm message within ${args.timeout} s`);
      sock.close();
      process.exit(seen === 0 ? 1 : 0);
    }, args.timeout * 1000).unref();
  }
  const lastSeq = new Map();
  for await (const [topic, body] of sock) {
    const msg = JSON.parse(body.toString());
    const t = topic.toString();
    if (lastSeq.has(t) && msg.seq > lastSeq.get(t) + 1)
      console.log(`lost ${msg.seq - lastSeq.get(t) - 1} message(s) on ${t}`);
    lastSeq.set(t, msg.seq);
    if (args.changes && !msg.change) continue;
    console.log(describe(msg));
    if (args.count && ++seen >= args.count) break;
  }
  sock.close();
}

main().catch((e) => {
  console.error(`alarms.js: ${e.message}`);
  process.exit(1);
});
