// What tbt-foxglove forwards, seen by a real client: messages per second per topic, and the
// latency from each sample's source timestamp (the DDS writer's clock, CLOCK_REALTIME) to its
// arrival in this client (the same machine's clock), against a running server and bus.
//
// node services/foxglove/bench/forward_bench.mjs [--url ws://127.0.0.1:8765] [--seconds 10]
//   [--topics rt/joint_states,rt/tbt/tactile,rt/imu]
// Uses the test client's packages (tests/foxglove/client, installed by deploy/web_setup.sh).
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '../../../tests/foxglove/client/package.json'));
const WebSocket = require('ws');
const { FoxgloveClient } = require('@foxglove/ws-protocol');

const { values: opt } = parseArgs({ options: {
  url: { type: 'string', default: 'ws://127.0.0.1:8765' },
  seconds: { type: 'string', default: '10' },
  topics: { type: 'string', default: 'rt/joint_states,rt/tbt/tactile,rt/imu' },
} });
const topics = opt.topics.split(',');
const client = new FoxgloveClient({ ws: new WebSocket(opt.url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const subs = new Map();
const stats = new Map(topics.map((t) => [t, { n: 0, bytes: 0, lat: [] }]));
let start = 0;
client.on('advertise', (channels) => {
  for (const c of channels) if (topics.includes(c.topic)) subs.set(client.subscribe(c.id), c.topic);
  start = performance.now();
  setTimeout(report, Number(opt.seconds) * 1000);
});
client.on('message', ({ subscriptionId, timestamp, data }) => {
  const now = BigInt(Math.round((performance.timeOrigin + performance.now()) * 1e3));  // us
  const s = stats.get(subs.get(subscriptionId));
  s.n += 1; s.bytes += data.byteLength;
  s.lat.push(Number(now - timestamp / 1000n) / 1000);  // ms
});
function pct(a, p) { const s = [...a].sort((x, y) => x - y); return s[Math.min(s.length - 1, Math.floor(p * s.length))]; }
function report() {
  const secs = (performance.now() - start) / 1000;
  console.log('| topic | messages/s | kB/s | latency p50 ms | p90 ms | p99 ms | max ms |');
  console.log('|---|---:|---:|---:|---:|---:|---:|');
  let total = 0;
  for (const [t, s] of stats) {
    total += s.n;
    if (s.n === 0) { console.log(`| ${t} | 0 | | | | | |`); continue; }
    console.log(`| ${t} | ${(s.n / secs).toFixed(1)} | ${(s.bytes / secs / 1000).toFixed(1)} | ${pct(s.lat, 0.5).toFixed(3)} | ${pct(s.lat, 0.9).toFixed(3)} | ${pct(s.lat, 0.99).toFixed(3)} | ${Math.max(...s.lat).toFixed(3)} |`);
  }
  console.log(`all: ${(total / secs).toFixed(1)} messages/s over ${secs.toFixed(1)} s`);
  client.close();
  process.exit(0);
}
