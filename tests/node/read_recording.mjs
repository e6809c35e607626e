// Reads a ckcmd recording with @mcap/core, the TypeScript MCAP library Foxglove and
// Lichtblick open files with, and checks every sample against what the daemon serves.
//
// It starts the real `ckcmd` on an ephemeral port and a scratch data dir, runs a 10 s
// accelerated paper run with `ckcmctl`, exports the run's CSV through the daemon, then
// reads `runs/RUN.mcap` twice, as Foxglove would: with the indexed reader (summary,
// chunk and message indexes: how a finished file is opened) and with the stream reader
// (record by record: how a file without a summary, e.g. one cut by a kill, is opened),
// decoding each `/samples` message with protobufjs from the schema's own descriptor set
// (@mcap/support's and Foxglove's way), and compares tick by tick, value by value,
// exactly. Then it cuts the file in the middle of its last chunk (as a kill leaves it) and
// checks that the stream reader yields exactly the samples of the chunks before it.
//
// Usage: node tests/node/read_recording.mjs [--bin-dir target/release]
//   (packages: @mcap/core @mcap/nodejs @mcap/support protobufjs; see .ci/run)

import { spawn, execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, statSync } from "node:fs";
import { open } from "node:fs/promises";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { createInterface } from "node:readline";
import assert from "node:assert/strict";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import protobufjs from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const FIELDS = [
  ["q_d_m", "q_d1_m", "q_d2_m"],
  ["q_m", "q1_m", "q2_m"],
  ["e_m", "e1_m", "e2_m"],
  ["e_s_m", "e_s1_m", "e_s2_m"],
  ["e_c_m", "e_c1_m", "e_c2_m"],
  ["s", "s1", "s2"],
  ["force_n", "force1_n", "force2_n"],
  ["h_hat_n", "h_hat1_n", "h_hat2_n"],
  ["estimation_error_n", "estimation_error1_n", "estimation_error2_n"],
  ["x_m", "x_m", "y_m"],
  ["x_d_m", "x_d_m", "y_d_m"],
];

const binArg = process.argv.indexOf("--bin-dir");
const binDir = resolve(binArg > 0 ? process.argv[binArg + 1] : "target/release");

function ctl(server, ...args) {
  return execFileSync(join(binDir, "ckcmctl"), ["--server", server, "--output", "json", ...args], {
    encoding: "utf8",
    timeout: 120_000,
  });
}

/** Starts ckcmd and resolves to [child, url] once it printed its address. */
function startDaemon(dataDir) {
  const child = spawn(
    join(binDir, "ckcmd"),
    ["--listen", "127.0.0.1:0", "--data-dir", dataDir, "--exit-on-stdin-eof"],
    {
      stdio: ["pipe", "pipe", "ignore"],
      // The side listeners (metrics, Foxglove) on ephemeral ports too.
      env: { ...process.env, CKCM__METRICS__LISTEN: "127.0.0.1:0", CKCM__FOXGLOVE__LISTEN: "127.0.0.1:0" },
    },
  );
  return new Promise((ok, fail) => {
    const lines = createInterface({ input: child.stdout });
    // `ckcmd metrics on …` and `ckcmd foxglove on …` come before the readiness line.
    const ready = "ckcmd listening on ";
    lines.on("line", (line) => {
      if (line.startsWith(ready)) {
        lines.removeAllListeners("line");
        ok([child, "http://" + line.slice(ready.length).split(" ")[0]]);
      }
    });
    child.once("exit", (code) => fail(new Error(`ckcmd exited ${code} before listening`)));
  });
}

/** CSV rows of the daemon's ExportCsv as objects. */
function parseCsv(text) {
  const [header, ...rows] = text.trimEnd().split("\n");
  const names = header.split(",");
  return rows.map((row) => Object.fromEntries(row.split(",").map((v, i) => [names[i], v])));
}

/** Exact equality of two doubles, NaN equal to NaN. */
const same = (a, b) => Object.is(a, b) || a === b || (Number.isNaN(a) && Number.isNaN(b));

/** The protobufjs type of `ckcm.v1.Sample` from a schema's FileDescriptorSet bytes. */
function sampleType(schema) {
  assert.equal(schema.name, "ckcm.v1.Sample");
  assert.equal(schema.encoding, "protobuf");
  const root = protobufjs.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(schema.data));
  return root.lookupType("ckcm.v1.Sample");
}

/** Every /samples message of `records` (an async or plain iterable of MCAP records). */
async function samplesOf(records, channels, schemas) {
  const out = [];
  for await (const record of records) {
    if (record.type === "Schema") schemas.set(record.id, record);
    if (record.type === "Channel") channels.set(record.id, record);
    if (record.type !== "Message") continue;
    const channel = channels.get(record.channelId);
    if (channel.topic !== "/samples") continue;
    const type = sampleType(schemas.get(channel.schemaId));
    out.push(type.toObject(type.decode(record.data), { longs: Number, defaults: true }));
  }
  return out;
}

/** The records of `bytes` through the stream reader, stopping quietly where they end. */
function* streamRecords(bytes) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(bytes);
  for (;;) {
    let record;
    try {
      record = reader.nextRecord();
    } catch {
      return; // a cut record: what came before stands
    }
    if (record === undefined) return;
    yield record;
  }
}

function compare(samples, served, label) {
  assert.equal(samples.length, served.length, `${label}: sample count`);
  let values = 0;
  samples.forEach((sample, k) => {
    const row = served[k];
    assert.equal(sample.tick, k, `${label}: tick ${k}`);
    assert.equal(Number(row.tick), k);
    assert.ok(same(sample.tS, Number(row.t_s)), `${label}: t_s at ${k}`);
    for (const [field, first, second] of FIELDS) {
      const got = sample[field.replace(/_([a-z])/g, (_, c) => c.toUpperCase())];
      const want = row[first] === "" ? [] : [Number(row[first]), Number(row[second])];
      assert.equal(got.length, want.length, `${label}: ${field} at ${k}`);
      got.forEach((v, i) => assert.ok(same(v, want[i]), `${label}: ${field}[${i}] at ${k}: ${v} != ${want[i]}`));
      values += got.length;
    }
  });
  return values;
}

const decompressHandlers = await loadDecompressHandlers();
const scratch = mkdtempSync(join(tmpdir(), "ckcm-node-mcap-"));
try {
  const [daemon, server] = await startDaemon(join(scratch, "data"));
  let runId, csvText;
  try {
    const controller = JSON.parse(ctl(server, "controllers", "create", "--law", "syn-tde-nftsmc")).id;
    const run = JSON.parse(
      ctl(server, "runs", "start", "--controller", controller, "--clock", "accelerated", "--duration", "10"),
    );
    runId = run.id;
    ctl(server, "runs", "wait", runId);
    ctl(server, "recordings", "export", runId, "--out", join(scratch, "run.csv"));
    csvText = readFileSync(join(scratch, "run.csv"), "utf8");
  } finally {
    daemon.stdin.end();
    await new Promise((ok) => daemon.once("exit", ok));
  }
  const served = parseCsv(csvText);
  const path = join(scratch, "data", "runs", `${runId}.mcap`);

  // The indexed reader: summary, chunk indexes, message indexes (Foxglove's path for a
  // finished file).
  const handle = await open(path, "r");
  const indexed = await McapIndexedReader.Initialize({
    readable: new FileHandleReadable(handle),
    decompressHandlers,
  });
  const topics = [...indexed.channelsById.values()].map((c) => `${c.topic}:${c.messageEncoding}`).sort();
  assert.deepEqual(topics, ["/events:json", "/samples:protobuf"]);
  let manifest;
  for await (const m of indexed.readMetadata({ name: "ckcm.manifest" })) {
    manifest = JSON.parse(m.metadata.get("manifest_json"));
  }
  assert.equal(manifest?.run_id, runId, "the ckcm.manifest metadata names the run");
  const indexedSamples = [];
  for await (const message of indexed.readMessages({ topics: ["/samples"], validateCrcs: true })) {
    indexedSamples.push(message);
  }
  const chunks = [...indexed.chunkIndexes].sort((a, b) => Number(a.chunkStartOffset - b.chunkStartOffset));
  assert.ok(chunks.length >= 2, `a 10 s run spans several chunks, got ${chunks.length}`);
  const last = chunks.at(-1);
  const cutAt = Number(last.chunkStartOffset + last.chunkLength / 2n);
  const beforeLast = indexedSamples.filter((m) => m.logTime < last.messageStartTime).length;
  const schemas = new Map(indexed.schemasById);
  const channels = new Map(indexed.channelsById);
  const fromIndex = await samplesOf(indexedSamples.map((m) => ({ ...m, type: "Message" })), channels, schemas);
  const events = [];
  for await (const message of indexed.readMessages({ topics: ["/events"] })) {
    events.push(JSON.parse(new TextDecoder().decode(message.data)));
  }
  await handle.close();
  assert.equal(events[0].kind, "manifest");
  assert.equal(events.at(-1).kind, "end");
  assert.equal(events.at(-1).end.ticks, served.length);
  const values = compare(fromIndex, served, "indexed reader");

  // The stream reader over the whole file, then over a file cut in its middle.
  const bytes = readFileSync(path);
  const streamed = await samplesOf(streamRecords(bytes), new Map(), new Map());
  compare(streamed, served, "stream reader");
  const cut = await samplesOf(streamRecords(bytes.subarray(0, cutAt)), new Map(), new Map());
  assert.equal(cut.length, beforeLast, "a file cut inside its last chunk keeps the earlier chunks' samples");
  compare(cut, served.slice(0, cut.length), "stream reader, cut file");

  console.log(
    `node @mcap/core reader ok: ${fromIndex.length} samples of ${runId} (indexed and stream readers), ` +
      `${values} values equal to ExportCsv's; cut inside its last of ${chunks.length} chunks it gives its ` +
      `first ${cut.length} samples; ${(statSync(path).size / fromIndex.length).toFixed(1)} B a sample`,
  );
} finally {
  rmSync(scratch, { recursive: true, force: true });
}
