#!/usr/bin/env node
// Print the alarms gearwatchd publishes: a minimal dashboard client in Node.js.
//
//   node alarms.js [ENDPOINT] [--machine NAME] [--count N] [--timeout S] [--changes]
//                  [--server-key FILE --client-key FILE]
//
// ENDPOINT defaults to tcp://127.0.0.1:5790 (the shipped [publish] endpoint). Every message
// is two frames, [topic, JSON]; the topics are alarm.<machine>, features.<machine>,
// levels.<machine> and status.<machine> (gearwatch-messages(7)). One line per alarm message, as alarms.py prints:
//
//   2026-12-14T23:40:00.123Z rig1 danger (was ok) ring_a.kurtosis=7.1 [alert 4, danger 6]
//   2026-12-14T23:40:16.500Z rig1 danger planet spall sev 1.01 [0.885-1.02] conf 0.52
//
// Encrypted publishing (docs/user-guide.md, Encrypted publishing): --server-key FILE (the daemon's .pub
// from `gearwatch keygen`) and --client-key FILE (this client's .key, whose public key the
// daemon's curve_allowed_clients lists), or GEARWATCH_SERVER_KEY / GEARWATCH_CLIENT_KEY in
// the environment. A client whose key the daemon does not list receives nothing.
//
// Needs the `zeromq` npm package (v6): `npm ci` in this directory installs the version that
// package-lock.json pins, with its prebuilt binary for Linux x64/arm64 (no compiler needed).
"use strict";
const fs = require("fs");
const zmq = require("zeromq");

// The keys of a gearwatch keygen file (common/net/zapauth.h), Z85 strings: public-key = "..." and
// secret-key = "..." lines, or a .pub line "KEY NAME". '#' starts a comment only at the start
// of a line, because it is a Z85 character too.
function readKeyFile(path) {
  const keys = {};
  let metadata = false;
  for (const raw of fs.readFileSync(path, "utf8").split("\n")) {
    const line = raw.trim();
    if (!line || line.startsWith("#")) continue;
    if (line === "curve" || line === "metadata") {  // czmq's zcert layout
      metadata = line === "metadata";
      continue;
    }
    const m = /^(public|secret)-key\s*=\s*"?([^"]*)"?$/.exec(line);
    if (m) {
      keys[m[1]] = m[2];
      metadata = false;
    } else if (!metadata && !keys.public) {  // a .pub line ("=" is a Z85 character too)
      keys.public = line.split(/\s+/)[0].replace(/"/g, "");
    }
  }
  for (const k of Object.values(keys))
    if (k.length !== 40) throw new Error(`${path}: a key is 40 Z85 characters, got "${k}"`);
  return keys;
}

function parseArgs(argv) {
  const a = { endpoint: "tcp://127.0.0.1:5790", machine: "", count: 0, timeout: 0, changes: false,
              serverKey: process.env.GEARWATCH_SERVER_KEY, clientKey: process.env.GEARWATCH_CLIENT_KEY };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    if (k === "--machine") a.machine = argv[++i];
    else if (k === "--count") a.count = Number(argv[++i]);
    else if (k === "--timeout") a.timeout = Number(argv[++i]);
    else if (k === "--changes") a.changes = true;
    else if (k === "--server-key") a.serverKey = argv[++i];
    else if (k === "--client-key") a.clientKey = argv[++i];
    else if (k === "-h" || k === "--help") {
      console.log("usage: node alarms.js [ENDPOINT] [--machine NAME] [--count N] [--timeout S] [--changes]\n" +
                  "                      [--server-key FILE --client-key FILE]\n" +
                  "  (or GEARWATCH_SERVER_KEY / GEARWATCH_CLIENT_KEY in the environment)");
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

// %.3g, as gearwatch prints severities
function g3(v) {
  return Number(v.toPrecision(3)).toString();
}

// A fault of the diagnosis as gearwatch diagnose and top print it (gearwatch-messages(7), the
// fault object): severity in the seed's units with its interval, or unknown with the rise in
// dB over the baseline; confidence 0..1.
function describeFault(f) {
  const conf = (f.confidence || 0).toFixed(2);
  if (f.severity === null || f.severity === undefined)
    return `${f.component} ${f.kind} sev unknown (+${(f.rise_db || 0).toFixed(1)} dB) conf ${conf}`;
  const high = f.severity_high === null || f.severity_high === undefined ? "" : g3(f.severity_high);
  return `${f.component} ${f.kind} sev ${g3(f.severity)} [${g3(f.severity_low || 0)}-${high}] conf ${conf}`;
}

function describe(msg) {
  const rules = (msg.rules || [])
    .filter((r) => r.level === "alert" || r.level === "danger")
    .map((r) => `${r.feature}=${fmtNum(r.value)}${r.over_baseline ? " dB over baseline" : ""}` +
                ` [alert ${r.alert}, danger ${r.danger}]`);
  for (const f of msg.faults || []) rules.push(describeFault(f));
  const change = msg.change ? ` (was ${msg.previous})` : "";
  return `${msg.wall_time} ${msg.machine} ${msg.state}${change} ${rules.join("; ") || "-"}`;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const opts = {};
  if (args.serverKey || args.clientKey) {
    if (!args.serverKey || !args.clientKey)
      throw new Error("CURVE needs both --server-key and --client-key");
    const server = readKeyFile(args.serverKey), client = readKeyFile(args.clientKey);
    if (!server.public || !client.public || !client.secret)
      throw new Error(`${args.serverKey}: no public key, or ${args.clientKey}: not a key pair`);
    Object.assign(opts, { curveServerKey: server.public, curvePublicKey: client.public,
                          curveSecretKey: client.secret });
  }
  const sock = new zmq.Subscriber(opts);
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
