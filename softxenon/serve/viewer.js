// softxenon serve's page script: the server's frames into the canvas, the page's keys and
// mouse out to the server, which drives the same controls as the GLFW window.
//
// Out, one small JSON message per event (softxenon/serve/session.py lists them): a key's
// KeyboardEvent.code, down or up (repeats not sent); the wheel's raw delta; mouse buttons;
// mouse moves while looking; a left click's frame pixel (its history, or none: a click on
// the same pixel, or the history's close button, hides it); "blur" when the page loses
// focus (nothing stays held); and
// an "ack" once a frame has come: the server sends no frame before that, so a slow link
// lowers the frame rate and nothing queues (and a frame that comes while the one before
// is still being decoded replaces any other waiting: only the newest is drawn).
// In: "hello" (the codes the server takes, the help's rows), "status" (the readout),
// "inspection" (the clicked pixel's history, drawn beside it with the pixel marked), and
// binary frames: a 4-byte header length, a JSON header, then a JPEG or PNG file.
"use strict";

(() => {
  const canvas = document.getElementById("frame");
  // opaque frames, drawn as they come: the compositor blends nothing under them, and the
  // canvas may skip the page's compositing (low latency)
  const context = canvas.getContext("2d", { alpha: false, desynchronized: true });
  const readout = document.getElementById("readout");
  const link = document.getElementById("link");
  const help = document.getElementById("help");
  const notice = document.getElementById("notice");
  const inspect = document.getElementById("inspect");
  const mark = document.getElementById("mark");
  const GAP = 8;             // CSS pixels between the inspected pixel and its history

  const token = new URLSearchParams(location.search).get("token");
  const address = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/frames" +
    (token ? "?token=" + encodeURIComponent(token) : "");

  let socket = null;
  let codes = new Set();     // the KeyboardEvent.code values the server takes
  const down = new Set();    // the codes this page has sent down and not up
  let status = {};           // the newest readout
  let inspection = { pixel: null };  // the newest pixel history
  let rightHeld = false;
  let moved = null;          // mouse movement not sent yet: {dx, dy}
  let releasedByM = false;   // the pointer lock ended because M turned mouse look off
  const received = [];       // [time, bytes] of the frames of the last 2 seconds

  // for tests and the curious: what came so far
  window.softxenon = { frames: 0, frame: 0, bytes: 0, inspection };

  function send(message) {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
  }

  function connect() {
    socket = new WebSocket(address);
    socket.binaryType = "arraybuffer";
    socket.onopen = () => { notice.textContent = ""; };
    socket.onmessage = (event) => {
      if (typeof event.data === "string") onText(JSON.parse(event.data));
      else onBinary(event.data);
    };
    socket.onclose = () => {
      down.clear();
      notice.textContent = "no connection to the server: trying again...";
      setTimeout(connect, 2000);
    };
  }

  function onText(message) {
    if (message.type === "hello") {
      codes = new Set(message.codes);
      const table = help.querySelector("table");
      table.replaceChildren(...message.help.map(([keys, what]) => {
        const row = document.createElement("tr");
        for (const text of [keys, what]) row.appendChild(document.createElement("td")).textContent = text;
        return row;
      }));
    } else if (message.type === "status") {
      status = message;
      readout.textContent = message.loading || message.readout || "";
      help.hidden = !message.help;
    } else if (message.type === "inspection") {
      inspection = window.softxenon.inspection = message;
      showInspection();
    }
  }

  // --- the pixel history: a table beside the pixel (tab-separated columns), the pixel marked ---
  function showInspection() {
    inspect.hidden = mark.hidden = !inspection.pixel;
    if (!inspection.pixel) return;
    inspect.querySelector("table").replaceChildren(...inspection.text.split("\n").map((line) => {
      const row = document.createElement("tr");
      const parts = line.split("\t");
      for (const part of parts) row.appendChild(document.createElement("td")).textContent = part;
      if (parts.length === 1) row.firstChild.colSpan = 2;
      return row;
    }));
    place();
  }

  function place() {  // where overlay.beside puts it in the window: below right, else above or left
    if (!inspection.pixel) return;
    const [x, y] = inspection.pixel;
    const scale = canvas.clientWidth / canvas.width;  // CSS pixels a frame pixel
    Object.assign(mark.style, { left: `${(x - 2) * scale}px`, top: `${(y - 2) * scale}px`,
                                width: `${5 * scale}px`, height: `${5 * scale}px`,
                                borderWidth: `${Math.max(1, scale)}px` });
    const cx = (x + 0.5) * scale, cy = (y + 0.5) * scale;
    const w = inspect.offsetWidth, h = inspect.offsetHeight;
    const left = cx + GAP + w <= canvas.clientWidth ? cx + GAP : Math.max(cx - GAP - w, 0);
    const top = cy + GAP + h <= canvas.clientHeight ? cy + GAP : Math.max(cy - GAP - h, 0);
    Object.assign(inspect.style, { left: `${left}px`, top: `${top}px` });
  }
  window.addEventListener("resize", place);
  document.getElementById("close").addEventListener("click", () => {
    if (inspection.pixel) send({ type: "click", x: inspection.pixel[0], y: inspection.pixel[1] });
  });

  let drawing = false;  // a frame is being decoded and drawn
  let next = null;      // the frame that came meanwhile: only the newest is kept
  const text = new TextDecoder();

  function onBinary(buffer) {
    const length = new DataView(buffer).getUint32(0);
    const header = JSON.parse(text.decode(new Uint8Array(buffer, 4, length)));
    const type = header.type === "screenshot" || header.format === "png" ? "image/png" : "image/jpeg";
    const bytes = new Uint8Array(buffer, 4 + length);  // the image file, not copied
    if (header.type === "screenshot") {
      download(new Blob([bytes], { type }), header.name);
      return;
    }
    // taken: the server may send the next one, which renders while this one decodes
    send({ type: "ack", frame: header.frame });
    received.push([performance.now(), buffer.byteLength]);
    window.softxenon.bytes += buffer.byteLength;
    next = { header, bytes, type };
    if (!drawing) draw();
  }

  async function draw() {
    drawing = true;
    while (next) {
      const { header, bytes, type } = next;
      next = null;
      // decoded off the main thread, as libjpeg-turbo decodes it (WebCodecs' ImageDecoder
      // would save the Blob but draws a JPEG's chroma coarser).  An untagged JPEG or PNG is
      // sRGB already, as the canvas is: asking for no colour conversion or no premultiplying
      // would only add a pass.
      let image;
      try {
        image = await createImageBitmap(new Blob([bytes], { type }));
      } catch (error) {  // not an image after all: the next frame will be
        console.warn("softxenon: a frame did not decode:", error);
        continue;
      }
      if (canvas.width !== header.width || canvas.height !== header.height) {
        canvas.width = header.width;
        canvas.height = header.height;
        place();
      }
      context.drawImage(image, 0, 0);
      image.close();
      window.softxenon.frames += 1;
      window.softxenon.frame = header.frame;  // the frame on the canvas
    }
    drawing = false;
  }

  function download(file, name) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(file);
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  // the frame rate and the link's throughput, over the last 2 seconds
  setInterval(() => {
    const now = performance.now();
    while (received.length && now - received[0][0] > 2000) received.shift();
    if (received.length < 2) {
      link.textContent = "--- fps  --- KB/s";
      return;
    }
    const seconds = (now - received[0][0]) / 1000;
    const bytes = received.reduce((sum, [, n]) => sum + n, 0);
    link.textContent = `${((received.length - 1) / seconds).toFixed(1)} fps  ` +
      `${(bytes / seconds / 1024).toFixed(0)} KB/s  ${(bytes / received.length / 1024).toFixed(0)} KB a frame`;
  }, 500);

  // --- keys: down and up, as the window's; the server applies held ones every frame ---
  window.addEventListener("keydown", (event) => {
    if (!codes.has(event.code) || event.ctrlKey || event.metaKey || event.altKey) return;  // the browser's
    event.preventDefault();
    if (event.repeat || down.has(event.code)) return;
    down.add(event.code);
    send({ type: "key", code: event.code, down: true });
    if (event.code === "KeyM") togglePointerLock();
  });
  window.addEventListener("keyup", (event) => {
    if (!down.has(event.code)) return;
    event.preventDefault();
    down.delete(event.code);
    send({ type: "key", code: event.code, down: false });
  });
  function lostFocus() {  // the key-ups will not come: the server lets go of this page's keys
    down.clear();
    rightHeld = false;
    send({ type: "blur" });
  }
  window.addEventListener("blur", lostFocus);
  document.addEventListener("visibilitychange", () => { if (document.hidden) lostFocus(); });

  // --- the mouse: wheel zoom, look with the right button held or after M ---
  canvas.addEventListener("wheel", (event) => {
    event.preventDefault();
    const deltaY = Math.max(-10000, Math.min(10000, event.deltaY));
    send({ type: "wheel", deltaY, deltaMode: event.deltaMode });
  }, { passive: false });
  canvas.addEventListener("contextmenu", (event) => event.preventDefault());
  canvas.addEventListener("mousedown", (event) => {
    canvas.focus();
    if (event.button === 2) rightHeld = true;
    send({ type: "button", button: event.button, down: true });
  });
  canvas.addEventListener("click", (event) => {  // a left click: that frame pixel's history
    if (event.button !== 0 || status.looking || document.pointerLockElement || !window.softxenon.frames) return;
    const rect = canvas.getBoundingClientRect();  // CSS pixels -> the frame's, from its top-left
    const x = Math.floor((event.clientX - rect.left) * canvas.width / rect.width);
    const y = Math.floor((event.clientY - rect.top) * canvas.height / rect.height);
    if (x >= 0 && y >= 0 && x < canvas.width && y < canvas.height) send({ type: "click", x, y });
  });
  window.addEventListener("mouseup", (event) => {
    if (event.button === 2) rightHeld = false;
    send({ type: "button", button: event.button, down: false });
  });
  window.addEventListener("mousemove", (event) => {
    if (!rightHeld && !status.looking) return;
    if (moved === null) {
      moved = { dx: 0, dy: 0 };
      requestAnimationFrame(() => {  // at most one message a display frame
        if (moved.dx || moved.dy) send({ type: "move", dx: moved.dx, dy: moved.dy });
        moved = null;
      });
    }
    moved.dx += event.movementX;
    moved.dy += event.movementY;
  });
  function togglePointerLock() {  // M: the cursor is hidden and held while it looks, as in the window
    if (document.pointerLockElement) {
      releasedByM = true;
      document.exitPointerLock();
    } else if (canvas.requestPointerLock) {
      const asked = canvas.requestPointerLock();
      if (asked && asked.catch) asked.catch(() => {});  // no pointer lock (headless): mouse look still works
    }
  }
  document.addEventListener("pointerlockchange", () => {
    if (!document.pointerLockElement && !releasedByM && status.mouse_look) {
      send({ type: "key", code: "KeyM", down: true });  // the browser let go (Esc): mouse look off too
      send({ type: "key", code: "KeyM", down: false });
    }
    releasedByM = false;
  });

  connect();
})();
