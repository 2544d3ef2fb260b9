// A real Foxglove WebSocket client against tbt-foxglove: @foxglove/ws-protocol's FoxgloveClient
// over the `ws` package, decoding with the schemas the server advertises (@foxglove/omgidl-*
// for the bus's CDR, @foxglove/rosmsg2-serialization for std_msgs/msg/String), as Foxglove does.
// Started by foxglove_process_test.cpp, which drives the bus and compares what this prints with
// what the bus carried.
//
// node client.mjs --url ws://127.0.0.1:PORT --mode MODE --out FILE [--samples N] [--topics a,b]
//   stream       check the advertised channels (--topics: every one must be there), send bad
//                messages (each must get an error status), subscribe to rt/joint_states,
//                rt/tbt/tactile and the robot's channels, write every decoded sample to --out as
//                JSON lines; a frame past the bound closes a second connection (1009) and this
//                one keeps streaming
//   publish-off  advertising and publishing are refused with an error status
//   publish      a bad joint command is refused (status), a good one is accepted; a page from
//                another origin and a request for another host are refused at the handshake
// Exit 0 when every check passed, 1 with the reason otherwise. Bounded: 60 s at most.
import fs from 'node:fs';
import { parseArgs } from 'node:util';
import WebSocket from 'ws';
import wsProtocol from '@foxglove/ws-protocol';
import { parseIDL } from '@foxglove/omgidl-parser';
import { MessageReader, MessageWriter } from '@foxglove/omgidl-serialization';
import rosmsg from '@foxglove/rosmsg';
import rosmsg2 from '@foxglove/rosmsg2-serialization';

// CommonJS packages: their exports through the default import.
const { FoxgloveClient } = wsProtocol;
const parseRosMsg = rosmsg.parse;
const Ros2Reader = rosmsg2.MessageReader;

const { values: opt } = parseArgs({
  options: {
    url: { type: 'string' }, mode: { type: 'string' }, out: { type: 'string' },
    samples: { type: 'string', default: '20' }, topics: { type: 'string', default: '' },
  },
});
for (const k of ['url', 'mode', 'out']) {
  if (!opt[k]) { console.error(`client: --${k} is required`); process.exit(2); }
}
const out = fs.openSync(opt.out, 'w');
const emit = (o) => fs.writeSync(out, JSON.stringify(o, (k, v) => (typeof v === 'bigint' ? v.toString() : v)) + '\n');
const log = (...a) => console.error('client:', ...a);
const fail = (why) => { log('FAILED:', why); emit({ failed: why }); process.exit(1); };
setTimeout(() => fail('the checks did not finish within 60 s'), 60000).unref();

// Waits for `pred` (checked at every event and every 20 ms), at most `s` seconds.
function until(what, pred, s = 15) {
  return new Promise((resolve, reject) => {
    const end = Date.now() + s * 1000;
    const tick = () => {
      const v = pred();
      if (v) return resolve(v);
      if (Date.now() > end) return reject(new Error(`timed out waiting for ${what}`));
      setTimeout(tick, 20);
    };
    tick();
  });
}

function connect(url) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const st = { ws, client, info: null, channels: new Map(), statuses: [], messages: [], closed: null };
  client.on('serverInfo', (i) => { st.info = i; });
  client.on('advertise', (cs) => { for (const c of cs) st.channels.set(c.id, c); });
  client.on('status', (s) => { st.statuses.push(s); log('status', s.level, s.message); });
  client.on('message', (m) => st.messages.push(m));
  client.on('close', (e) => { st.closed = { code: e.code, reason: e.reason }; });
  client.on('error', (e) => log('error', e?.message ?? e));
  return st;
}

// The handshake's answer to a client that is refused: the HTTP status, or 'open'.
function handshake(url, options) {
  return new Promise((resolve) => {
    const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL], options);
    ws.on('open', () => { ws.close(); resolve('open'); });
    ws.on('unexpected-response', (req, res) => { resolve(res.statusCode); req.destroy(); });
    ws.on('error', () => resolve('error'));
  });
}

function byTopic(st, topic) {
  for (const c of st.channels.values()) if (c.topic === topic) return c;
  return undefined;
}

function decoderFor(c) {
  if (c.encoding === 'cdr' && c.schemaEncoding === 'omgidl') {
    const r = new MessageReader(c.schemaName, parseIDL(c.schema));
    return (bytes) => r.readMessage(bytes);
  }
  if (c.encoding === 'cdr' && c.schemaEncoding === 'ros2msg') {
    const r = new Ros2Reader(parseRosMsg(c.schema, { ros2: true }));
    return (bytes) => r.readMessage(bytes);
  }
  if (c.encoding === 'json') return (bytes) => JSON.parse(new TextDecoder().decode(bytes));
  throw new Error(`channel ${c.topic}: no decoder for ${c.encoding}/${c.schemaEncoding}`);
}

// A status error arrives after `send` (and none was expected before it).
async function expectError(st, what, send, match) {
  const before = st.statuses.length;
  send();
  const s = await until(`an error status for ${what}`,
    () => st.statuses.slice(before).find((x) => x.level === 2));
  if (match && !match.test(s.message)) fail(`${what}: the status says '${s.message}', not ${match}`);
  emit({ refused: what, message: s.message });
  return s;
}

async function stream() {
  const st = connect(opt.url);
  await until('serverInfo', () => st.info);
  const wanted = opt.topics.split(',').filter(Boolean);
  await until('the advertised channels', () => wanted.every((t) => byTopic(st, t)) && st.channels.size > 0);
  for (const c of st.channels.values()) {
    if (c.encoding === 'cdr') decoderFor(c);  // every advertised CDR schema parses
  }
  emit({ info: st.info, channels: [...st.channels.values()].map((c) => ({
    id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding })) });

  // Bad messages: each gets an error status; the connection stays.
  await expectError(st, 'not JSON', () => st.ws.send('this is not json'), /not JSON/);
  await expectError(st, 'an unknown op', () => st.ws.send('{"op":"launchRocket"}'), /unknown op/);
  await expectError(st, 'an unknown channel', () => st.ws.send(JSON.stringify(
    { op: 'subscribe', subscriptions: [{ id: 4000, channelId: 999999 }] })), /not advertised/);
  await expectError(st, 'a negative id', () => st.ws.send(JSON.stringify(
    { op: 'subscribe', subscriptions: [{ id: -1, channelId: 1 }] })), /integer/);
  await expectError(st, 'a deep document', () => st.ws.send('['.repeat(100000)), /deeper/);
  await expectError(st, 'an unknown binary opcode', () => st.ws.send(Buffer.from([9, 1, 2, 3, 4, 5])), /opcode/);
  await expectError(st, 'a parameter request', () => st.client.getParameters(['x']), /not offered/);

  const topics = ['rt/joint_states', 'rt/tbt/tactile', '/robot_description', '/tbt/skin_map', '/tf', '/tbt/skin'];
  const subs = new Map();
  for (const t of topics) {
    const c = byTopic(st, t);
    if (!c) fail(`${t} is not advertised`);
    subs.set(st.client.subscribe(c.id), { topic: t, decode: decoderFor(c) });
  }
  const counts = new Map(topics.map((t) => [t, 0]));
  let seen = 0;
  const drain = () => {
    for (; seen < st.messages.length; ++seen) {
      const m = st.messages[seen];
      const s = subs.get(m.subscriptionId);
      if (!s) fail(`a message for subscription ${m.subscriptionId}, which is not one of ours`);
      const bytes = new Uint8Array(m.data.buffer, m.data.byteOffset, m.data.byteLength);
      const v = s.decode(bytes);
      counts.set(s.topic, counts.get(s.topic) + 1);
      const rec = { topic: s.topic, timestamp: m.timestamp };
      if (s.topic === 'rt/joint_states') {
        rec.stamp = v.header.stamp; rec.name = v.name; rec.position = Array.from(v.position);
      } else if (s.topic === 'rt/tbt/tactile') {
        rec.seq = v.seq; rec.stamp = v.header.stamp; rec.pressure = Array.from(v.pressure);
      } else if (s.topic === '/robot_description') {
        rec.data = v.data;
      } else if (s.topic === '/tbt/skin_map') {
        rec.robot = v.robot; rec.sensors = v.sensors.map((x) => ({ id: x.id, name: x.name, link: x.link }));
      } else if (s.topic === '/tf') {
        rec.transforms = v.transforms.length; rec.frames = v.transforms.map((x) => x.child_frame_id);
      } else if (s.topic === '/tbt/skin') {
        rec.entities = v.entities.length;
        rec.cubes = v.entities.reduce((n, e) => n + e.cubes.length, 0);
      }
      emit(rec);
    }
  };
  const n = Number(opt.samples);
  await until(`${n} samples of rt/joint_states and rt/tbt/tactile, the robot's channels`, () => {
    drain();
    return counts.get('rt/joint_states') >= n && counts.get('rt/tbt/tactile') >= n &&
      counts.get('/robot_description') >= 1 && counts.get('/tbt/skin_map') >= 1 &&
      counts.get('/tf') >= 1 && counts.get('/tbt/skin') >= 1;
  }, 40);

  // A frame past the bound: its connection is closed (1009, too big); this one keeps serving.
  const big = connect(opt.url);
  await until('serverInfo on a second connection', () => big.info);
  big.ws.send('x'.repeat(2 * 1024 * 1024));
  const closed = await until('the oversized frame\'s connection closed', () => big.closed);
  emit({ oversized: closed });
  // 1009 (too big) is the server's close frame; when the server drops the socket with the rest of
  // the frame unread, the kernel's reset can overtake that frame and the client sees 1006.
  if (closed.code !== 1009 && closed.code !== 1006) fail(`the oversized frame closed its connection with ${closed.code}, not 1009`);
  const after = counts.get('rt/joint_states');
  await until('rt/joint_states still streaming after the bad messages', () => { drain(); return counts.get('rt/joint_states') > after; }, 20);
  emit({ done: Object.fromEntries(counts) });
  st.client.close();
}

function jointCommand(st) {
  const c = byTopic(st, 'rt/tbt/joint_command');
  if (!c) fail('rt/tbt/joint_command is not advertised');
  const writer = new MessageWriter(c.schemaName, parseIDL(c.schema), { kind: 0x01 });
  const id = st.client.advertise({ topic: c.topic, encoding: 'cdr', schemaName: c.schemaName });
  const encode = (name, position) => writer.writeMessage({
    header: { stamp: { sec: 0, nanosec: 0 }, frame_id: '' }, name, position,
    max_velocity: [], mode: [], motion_time: 0, playback_rate: 0 });
  return { id, encode, channel: c };
}

async function publishOff() {
  const st = connect(opt.url);
  await until('serverInfo', () => st.info && st.channels.size > 0);
  if (st.info.capabilities.includes('clientPublish')) fail('the server offers clientPublish although it is off');
  emit({ capabilities: st.info.capabilities });
  let cmd;
  await expectError(st, 'advertise with publishing off', () => { cmd = jointCommand(st); }, /publishing is off/);
  await expectError(st, 'a message with publishing off',
    () => st.client.sendMessage(cmd.id, cmd.encode([opt.topics.split(',')[0]], [0.2])), /publishing is off/);
  // Still serving: a subscription gets its message.
  const c = byTopic(st, '/robot_description');
  st.client.subscribe(c.id);
  await until('a message after the refusals', () => st.messages.length > 0);
  emit({ done: true });
  st.client.close();
}

async function publish() {
  const [joint, position] = opt.topics.split(',');
  const st = connect(opt.url);
  await until('serverInfo', () => st.info && st.channels.size > 0);
  if (!st.info.capabilities.includes('clientPublish')) fail('the server does not offer clientPublish');
  const before = st.statuses.length;
  const cmd = jointCommand(st);
  await expectError(st, 'a joint the robot lacks',
    () => st.client.sendMessage(cmd.id, cmd.encode(['no.such.joint'], [0.1])), /no\.such\.joint/);
  await expectError(st, 'a position that is not finite',
    () => st.client.sendMessage(cmd.id, cmd.encode([joint], [NaN])), /finite/);
  await expectError(st, 'bytes that do not decode',
    () => st.client.sendMessage(cmd.id, new Uint8Array([0, 1, 0, 0, 200, 0, 0, 0])), /decode|ends/);
  await expectError(st, 'a topic clients may not publish on', () => st.client.advertise(
    { topic: 'rt/joint_states', encoding: 'cdr', schemaName: 'sensor_msgs::msg::dds_::JointState_' }), /may not publish/);
  const errors = st.statuses.length;
  st.client.sendMessage(cmd.id, cmd.encode([joint], [Number(position)]));
  emit({ sent: { name: [joint], position: [Number(position)] } });
  // No status answers a published message; one more request proves it was handled.
  await expectError(st, 'an unknown op after the good command', () => st.ws.send('{"op":"x"}'), /unknown op/);
  if (st.statuses.slice(errors, -1).some((s) => s.level === 2)) fail('the good command was refused');
  if (st.statuses.slice(before).length === 0) fail('no status at all');

  const base = new URL(opt.url);
  const origin = await handshake(opt.url, { origin: 'http://evil.example' });
  const host = await handshake(opt.url, { headers: { Host: `evil.example:${base.port}` } });
  const plain = await handshake(opt.url, {});
  emit({ handshakes: { origin, host, plain } });
  if (origin !== 403) fail(`a page from another origin got ${origin}, not 403`);
  if (host !== 403) fail(`a request for another host got ${host}, not 403`);
  if (plain !== 'open') fail(`a plain client got ${plain}, not a connection`);
  emit({ done: true });
  st.client.close();
}

try {
  if (opt.mode === 'stream') await stream();
  else if (opt.mode === 'publish-off') await publishOff();
  else if (opt.mode === 'publish') await publish();
  else fail(`unknown --mode ${opt.mode}`);
} catch (e) {
  fail(e.message ?? String(e));
}
fs.closeSync(out);
process.exit(0);
