import { chromium } from './node_modules/playwright-core/index.mjs';
const base = 'http://127.0.0.1:8080';
const j = async (path, body) => {
  const r = await fetch(base + path, body === undefined ? {} : {method: 'POST', headers: {'Content-Type': 'application/json'}, body: JSON.stringify(body)});
  const t = await r.text(); if (!r.ok) throw new Error(path + ' ' + r.status + ' ' + t); return JSON.parse(t);
};
const sleep = (ms) => new Promise(r => setTimeout(r, ms));
const state = () => j('/api/state');
async function press(sensors, force = 1.5) {
  const before = (await state()).latest_episode?.episode ?? 0;
  for (const s of sensors) await j('/api/touch', {sensor: s, force, duration: 0.8});
  for (let i = 0; i < 100; ++i) {
    const s = await state();
    if (s.latest_episode && s.latest_episode.episode > before && s.latest_episode.final) return s.latest_episode.episode;
    await sleep(100);
  }
  throw new Error('no final interpretation');
}
async function teach(ep, joints) {
  const taught = (await state()).taught;
  await j('/api/pedal', {pressed: true, episode: ep});
  const s = await state();
  const names = (await j('/api/robot')).motors.map(m => m.name);
  const body = {};
  for (const [n, d] of Object.entries(joints)) body[n] = s.posture[names.indexOf(n)] + d;
  await j('/api/joints', body);
  await j('/api/pedal', {pressed: false});
  for (let i = 0; i < 100; ++i) { if ((await state()).taught > taught) return; await sleep(100); }
  throw new Error('not taught');
}
const browser = await chromium.launch({executablePath: '/usr/bin/chromium', args: ['--no-sandbox']});
const page = await browser.newPage({viewport: {width: 1366, height: 768}});
page.on('console', m => { if (m.type() === 'error') console.log('page error:', m.text()); });
await page.goto(base + '/');
await j('/api/hold', {held: true});
await sleep(4000);
const panel = async (name) => {
  await page.screenshot({path: `/tmp/s25/shots/${name}.png`});
  const text = await page.evaluate(() => document.querySelector('#interp-box').innerText);
  console.log(`--- ${name}:\n${text}`);
};
let ep = await press([80]); await sleep(500); await panel('1_headtop_untaught');
await teach(ep, {'m01.neckP': 0.25}); await sleep(800);
ep = await press([80, 37]); await sleep(500); await panel('2_combo_first');
await teach(ep, {'m03.waistP': 0.2}); await sleep(800);
ep = await press([37]); await sleep(500); await panel('3_chest_alone');
ep = await press([80]); await sleep(500); await panel('4_headtop_again');
console.log('state', JSON.stringify({taught: (await state()).taught, touches: (await state()).touches}));
await browser.close();
