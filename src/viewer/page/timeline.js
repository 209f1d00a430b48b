// SPDX-License-Identifier: MIT
//
// The timeline bar under the view, for a file `animera view` plays: play and pause, a frame back and
// forward, a slider over the clip's frames, the speed, and a loop range (in and out at the frame shown,
// or the whole clip). Each control sends the player a command over the page's WebSocket
// (viewer/player_commands.h lists them); what the bar shows comes from the frame message's `player`
// field, so it always tells where the player is, not where the page asked it to be. Keyboard: space
// plays or pauses, the left and right arrows step a frame. The bar shows only while the feed says
// there is a player. Its state is also written into its dataset for tests.

function Element(tag, attributes, text) {
  const e = document.createElement(tag);
  Object.assign(e, attributes);
  if (text) e.textContent = text;
  return e;
}

export class Timeline {
  // `root`: the bar's element; `send(command)`: sends an object to the player.
  constructor(root, send) {
    this.root = root;
    this.send = send;
    this.player = null;
    this.play = Element("button", { id: "timeline-play", title: "play or pause (space)" }, "pause");
    this.back = Element("button", { id: "timeline-back", title: "a frame back (left arrow)" }, "◀|");
    this.forward = Element("button", { id: "timeline-forward", title: "a frame on (right arrow)" }, "|▶");
    this.slider = Element("input", { id: "timeline-slider", type: "range", min: 0, max: 0, step: 1, value: 0 });
    this.frame = Element("span", { id: "timeline-frame" }, "0 / 0");
    this.speed = Element("select", { id: "timeline-speed", title: "speed" });
    for (const x of [0.25, 0.5, 1, 2, 4]) this.speed.append(Element("option", { value: String(x), selected: x === 1 }, `${x}×`));
    this.loopIn = Element("button", { id: "timeline-in", title: "loop from the frame shown" }, "in");
    this.loopOut = Element("button", { id: "timeline-out", title: "loop up to the frame shown" }, "out");
    this.loopAll = Element("button", { id: "timeline-all", title: "loop the whole clip" }, "all");
    this.range = Element("span", { id: "timeline-range" });
    root.append(this.back, this.play, this.forward, this.slider, this.frame, this.speed, this.loopIn, this.loopOut, this.loopAll, this.range);

    this.play.onclick = () => this.Toggle();
    this.back.onclick = () => this.send({ command: "step", by: -1 });
    this.forward.onclick = () => this.send({ command: "step", by: 1 });
    // While the slider is held, it shows where it is dragged to, not the player's last frame.
    this.slider.oninput = () => { this.dragging = true; this.send({ command: "seek", frame: Number(this.slider.value) }); };
    this.slider.onchange = () => { this.dragging = false; };
    this.speed.onchange = () => this.send({ command: "speed", speed: Number(this.speed.value) });
    this.loopIn.onclick = () => this.Loop(this.player.frame, Math.max(this.player.frame, this.player.loop[1]));
    this.loopOut.onclick = () => this.Loop(Math.min(this.player.frame, this.player.loop[0]), this.player.frame);
    this.loopAll.onclick = () => this.Loop(0, this.player.frames - 1);
    window.addEventListener("keydown", (event) => this.Key(event));
  }

  Toggle() { if (this.player) this.send({ command: this.player.playing ? "pause" : "play" }); }
  Loop(first, last) { if (this.player) this.send({ command: "loop", first, last }); }

  Key(event) {
    if (!this.player || event.altKey || event.ctrlKey || event.metaKey) return;
    const tag = event.target && event.target.tagName;
    if (tag === "SELECT" || (tag === "INPUT" && event.target !== this.slider)) return;  // the key is theirs
    if (tag === "BUTTON") event.target.blur();  // or the space would press the button too, on its release
    if (event.key === " ") this.Toggle();
    else if (event.key === "ArrowLeft") this.send({ command: "step", by: -1 });
    else if (event.key === "ArrowRight") this.send({ command: "step", by: 1 });
    else return;
    event.preventDefault();
  }

  // The frame message's `player` field: null where there is no player (the bar hides).
  Update(player) {
    this.player = player || null;
    this.root.hidden = !this.player;
    if (!this.player) return;
    const { frame, frames, playing, speed, loop } = this.player;
    this.slider.max = frames - 1;
    if (!this.dragging) this.slider.value = frame;
    this.frame.textContent = `${frame} / ${frames}`;
    this.play.textContent = playing ? "pause" : "play";
    if (document.activeElement !== this.speed) this.speed.value = String(speed);
    this.range.textContent = loop[0] === 0 && loop[1] === frames - 1 ? "" : `loop ${loop[0]}–${loop[1]}`;
    Object.assign(this.root.dataset, { frame, frames, playing: playing ? "yes" : "no", speed, loopFirst: loop[0], loopLast: loop[1] });
  }
}
