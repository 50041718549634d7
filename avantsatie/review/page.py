"""The review page: one self-contained HTML file (no network, no external script) with its videos beside it.

The videos share one time, the session's: the first `<video>` (the webcam's when the session was filmed)
leads, the others follow it (play, pause, and a seek when they drift more than a frame apart). Clicking
a timeline item seeks every video there. `window.review` exposes `seek(t)` and the videos, for tests.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from dataclasses import dataclass

from avantsatie.review.timeline import Item


@dataclass(frozen=True, slots=True)
class Clip:
    """One video of the page: its file (beside the page), title and MIME type."""

    file: str
    title: str
    mime: str


STYLE = """
body{font:14px system-ui,sans-serif;margin:0;background:#14161e;color:#e2e6f0}
header{padding:8px 14px;background:#1e2130}h1{font-size:17px;margin:0}header p{margin:2px 0;color:#8c94aa}
#videos{display:flex;gap:8px;padding:8px;align-items:flex-start}
figure{margin:0;flex:1;min-width:0}figure video{width:100%;background:#000}figcaption{color:#8c94aa}
#controls{padding:4px 14px;display:flex;gap:12px;align-items:center}
#bar{position:relative;height:28px;margin:4px 14px;background:#1e2130;cursor:pointer}
#bar span{position:absolute;top:4px;width:2px;height:20px;background:#8c94aa}
#bar span.hot{background:#ff8a4c}#bar span.cold{background:#6eb4ff}#bar span.correct{background:#56d8ba}
#cursor{position:absolute;top:0;width:2px;height:28px;background:#fff}
#items{list-style:none;margin:0;padding:0 14px 20px;columns:2}
#items li{padding:2px 4px;cursor:pointer;break-inside:avoid}#items li:hover,#items li.now{background:#2c3042}
#items li .t{color:#8c94aa;font-variant-numeric:tabular-nums;margin-right:6px}
li.hot .l{color:#ff8a4c}li.cold .l{color:#6eb4ff}li.correct .l{color:#56d8ba}li.screen .l{color:#c8c2a8}
"""

SCRIPT = """
const items = JSON.parse(document.getElementById('events').textContent);
const videos = [...document.querySelectorAll('video')];
const lead = videos[0];
const end = Math.max(...items.map(i => i.t), 1);
const bar = document.getElementById('bar'), cursor = document.getElementById('cursor');
const list = document.getElementById('items'), clock = document.getElementById('clock');
function seek(t) {
  for (const v of videos) v.currentTime = Math.max(0, isFinite(v.duration) ? Math.min(t, v.duration) : t);
  show(t);
}
function show(t) {
  cursor.style.left = (100 * t / end) + '%';
  clock.textContent = t.toFixed(1) + ' s';
  let now = -1;
  items.forEach((it, k) => { if (it.t <= t + 0.05) now = k; });
  list.querySelectorAll('li.now').forEach(li => li.classList.remove('now'));
  if (now >= 0) list.children[now].classList.add('now');
}
items.forEach(it => {
  const li = document.createElement('li');
  li.className = it.kind + (it.tone ? ' ' + it.tone : '');
  li.dataset.t = it.t;
  li.innerHTML = '<span class="t">' + it.t.toFixed(1) + ' s</span><span class="l"></span>';
  li.querySelector('.l').textContent = it.label;
  li.onclick = () => seek(it.t);
  list.appendChild(li);
  if (it.kind === 'guess') {
    const mark = document.createElement('span');
    mark.className = it.tone; mark.style.left = (100 * it.t / end) + '%'; mark.title = it.label;
    bar.appendChild(mark);
  }
});
bar.onclick = e => seek(end * (e.clientX - bar.getBoundingClientRect().left) / bar.clientWidth);
document.getElementById('play').onclick = () => lead.paused ? lead.play() : lead.pause();
lead.addEventListener('play', () => videos.slice(1).forEach(v => v.play()));
lead.addEventListener('pause', () => videos.slice(1).forEach(v => v.pause()));
lead.addEventListener('seeked', () => { for (const v of videos.slice(1)) v.currentTime = lead.currentTime; });
lead.addEventListener('timeupdate', () => {
  for (const v of videos.slice(1))
    if (Math.abs(v.currentTime - lead.currentTime) > 0.15 && lead.currentTime < v.duration)
      v.currentTime = lead.currentTime;
  show(lead.currentTime);
});
window.review = {seek, videos, items};
"""


def review_html(title: str, subtitle: str, clips: Sequence[Clip], items: Sequence[Item]) -> str:
    """The page: the clips side by side (the first leads), the guess bar, and the clickable events."""
    figures = "\n".join(
        f'<figure><video preload="auto" muted playsinline src="{html.escape(c.file)}"'
        f' data-title="{html.escape(c.title)}"></video>'
        f"<figcaption>{html.escape(c.title)}</figcaption></figure>"
        for c in clips
    )
    events = json.dumps([i.as_dict() for i in items]).replace("</", "<\\/")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width,initial-scale=1"><style>{STYLE}</style></head>
<body><header><h1>{html.escape(title)}</h1><p>{html.escape(subtitle)}</p></header>
<div id="videos">
{figures}
</div>
<div id="controls"><button id="play">play / pause</button><span id="clock">0.0 s</span>
<span>guesses: <b style="color:#ff8a4c">Hot</b> <b style="color:#6eb4ff">Cold</b>
<b style="color:#56d8ba">correct</b>; click anywhere to seek every video</span></div>
<div id="bar"><div id="cursor"></div></div>
<ol id="items"></ol>
<script type="application/json" id="events">{events}</script>
<script>{SCRIPT}</script>
</body></html>
"""
