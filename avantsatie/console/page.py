"""The console's page: phone first, one column of cards, live by polling `/api/status` once a second.

Green / amber / red per device; the camera's picture refreshed at most twice a second, and only while
the page is visible; the operator's buttons post `/api/action` and show what the installation answered.
The script is inline and allowed by its hash alone (Content-Security-Policy): nothing loads from elsewhere.
"""

from __future__ import annotations

import base64
import hashlib

SCRIPT = r"""
const token = new URLSearchParams(location.search).get('token') || '';
const q = (path) => path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
const $ = (id) => document.getElementById(id);
const esc = (v) => String(v).replace(/[&<>"']/g, (c) => ({'&': '&amp;', '<': '&lt;', '>': '&gt;',
  '"': '&quot;', "'": '&#39;'})[c]);
const COLOR = {ok: 'green', resting: 'amber', missing: 'amber', offline: 'red'};
let busy = false;

function dot(state) { return `<span class="dot ${COLOR[state] || 'amber'}"></span>`; }
function row(k, v) {
  return `<tr><th>${esc(k)}</th><td>${v === null || v === undefined ? '—' : esc(v)}</td></tr>`;
}
function fault(f) { return f ? `${f.reason} (${f.utc})` : null; }

function render(s) {
  const sess = s.session;
  $('session').innerHTML = sess === null ? '<p>Between sessions</p>' : '<table>' +
    row('participant', sess.participant) + row('condition', sess.condition) +
    row('session', sess.index) + row('screen', sess.screen) + row('level', sess.level) +
    row('elapsed', sess.elapsed_s.toFixed(0) + ' s') + row('paused', sess.paused ? 'yes' : 'no') + '</table>';
  $('session-card').dataset.paused = sess !== null && sess.paused ? 'yes' : 'no';
  $('session-card').dataset.screen = sess === null ? '' : sess.screen;
  const d = s.devices;
  let html = '';
  for (const name of ['piano', 'camera', 'servos']) {
    const dev = d[name];
    html += `<div class="device" id="dev-${name}" data-state="${esc(dev.state)}">${dot(dev.state)}` +
      `<b>${name}</b> ${esc(dev.state)}` +
      (dev.last_fault ? `<div class="fault">last fault: ${esc(fault(dev.last_fault))}</div>` : '') + '</div>';
  }
  const joints = d.servos.joints.map((j) =>
    `<tr><th>${dot(j.online ? 'ok' : 'offline')}${esc(j.joint)}</th>` +
    `<td>${j.temperature_c === null ? '—' : esc(j.temperature_c) + ' °C'}</td>` +
    `<td>${j.voltage_v === null ? '—' : esc(j.voltage_v) + ' V'}</td></tr>`).join('');
  html += `<table class="joints">${joints}</table>`;
  if (d.servos.board) html += `<p>${dot(d.servos.board.link)}board link ${esc(d.servos.board.link)}</p>`;
  $('devices').innerHTML = html;
  const t = s.today;
  const outcomes = Object.entries(t.by_outcome).map(([k, n]) => `${n} ${k}`).join(', ') || 'none';
  let today = '<table>' + row('sessions', `${t.sessions} (${outcomes})`) + row('faults', t.faults);
  if (s.study) today += row('study', `${s.study.done} done, ${s.study.left} left`);
  const c = s.controller;
  if (c) today += row('controller', `${c.rate_hz} Hz, ${c.missed_ticks} missed, p99 ${c.jitter_p99_ms} ms`);
  if (s.disk) today += row('disk free', s.disk.free_gb === null ? null : s.disk.free_gb.toFixed(1) + ' GB');
  $('today').innerHTML = today + '</table>';
  const warn = s.disk && s.disk.warning;
  $('disk-warning').hidden = !warn;
  $('disk-warning').textContent = warn || '';
}

async function refresh() {
  try {
    const r = await fetch(q('/api/status'), {cache: 'no-store'});
    if (!r.ok) throw new Error('HTTP ' + r.status);
    render(await r.json());
    $('link').hidden = true;
  } catch (e) {
    $('link').hidden = false;
    $('link').textContent = 'No answer from the installation (' + e.message + ')';
  }
}

async function act(action) {
  if (busy) return;
  busy = true;
  $('result').textContent = action + '…';
  try {
    const r = await fetch(q('/api/action'), {method: 'POST', headers: {'Content-Type': 'application/json'},
      body: JSON.stringify({action})});
    const body = await r.json();
    $('result').dataset.status = r.status;
    $('result').textContent = r.ok ? `${action}: ${body.detail}` : `${action} refused: ${body.error}`;
  } catch (e) {
    $('result').textContent = action + ' failed: ' + e.message;
  } finally {
    busy = false;
    refresh();
  }
}

let loading = false;
function camera() {
  if (loading || document.visibilityState !== 'visible' || !$('camera-card').open) return;
  loading = true;
  $('camera').src = q('/api/camera.jpg?n=' + Date.now());
}
$('camera').addEventListener('load', () => { loading = false; });
$('camera').addEventListener('error', () => { loading = false; });

for (const b of document.querySelectorAll('button[data-action]')) {
  b.addEventListener('click', () => act(b.dataset.action));
}
refresh();
setInterval(refresh, 1000);
camera();
setInterval(camera, 500);
"""

_HASH = base64.b64encode(hashlib.sha256(SCRIPT.encode()).digest()).decode()
CSP = (
    f"default-src 'none'; script-src 'sha256-{_HASH}'; style-src 'unsafe-inline'; img-src 'self';"
    " connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)

ACTION_BUTTONS = (
    ("pause", "Pause"),
    ("resume", "Resume"),
    ("rest", "Robot to rest"),
    ("wake", "Robot back"),
    ("abort", "Abort session"),
    ("next", "Next participant"),
)

STYLE = """
* { box-sizing: border-box; }
body { font: 16px/1.4 system-ui, sans-serif; margin: 0; padding: 8px; background: #f4f4f2; color: #222; }
h1 { font-size: 1.2rem; margin: 4px 4px 8px; }
section, details { background: #fff; border-radius: 10px; padding: 10px 12px; margin: 0 0 10px; }
h2, summary { font-size: 1rem; margin: 0 0 6px; font-weight: 600; }
table { border-collapse: collapse; width: 100%; }
th, td { text-align: left; padding: 2px 4px; vertical-align: top; overflow-wrap: anywhere; }
th { font-weight: 500; color: #555; width: 40%; }
.joints th { width: 50%; white-space: nowrap; }
.dot { display: inline-block; width: 12px; height: 12px; border-radius: 50%; margin-right: 6px; }
.green { background: #2a9d3a; } .amber { background: #e0a100; } .red { background: #d62828; }
.device { padding: 4px 0; } .fault { font-size: .85rem; color: #8a2a2a; overflow-wrap: anywhere; }
.buttons { display: grid; grid-template-columns: 1fr 1fr; gap: 8px; }
button { font: inherit; padding: 12px 6px; border-radius: 8px; border: 1px solid #999; background: #fafafa; }
button:active { background: #ddd; }
#result { min-height: 1.4em; margin-top: 8px; overflow-wrap: anywhere; }
.banner { background: #d62828; color: #fff; padding: 8px; border-radius: 8px; margin-bottom: 10px; }
.warning { background: #e0a100; color: #222; }
img { width: 100%; height: auto; border-radius: 6px; background: #ccc; }
"""


def console_page() -> str:
    """The page (the token is read from its own address by the script)."""
    buttons = "".join(
        f'<button type="button" data-action="{a}">{label}</button>' for a, label in ACTION_BUTTONS
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>AvantSatie console</title><style>{STYLE}</style></head>
<body>
<h1>AvantSatie console</h1>
<div id="link" class="banner" hidden></div>
<div id="disk-warning" class="banner warning" hidden></div>
<section id="session-card"><h2>Session</h2><div id="session">…</div></section>
<section><h2>Operator</h2><div class="buttons">{buttons}</div><div id="result" role="status"></div></section>
<section><h2>Devices</h2><div id="devices">…</div></section>
<details id="camera-card" open><summary>Camera</summary><img id="camera" alt="the camera's view"></details>
<section><h2>Today</h2><div id="today">…</div></section>
<script>{SCRIPT}</script>
</body></html>
"""
