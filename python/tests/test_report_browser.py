"""The sweep report (report.html) in a real headless browser: Debian's `chromium`, driven
through the DevTools protocol over `--remote-debugging-pipe` (no extra packages, no port).

Checks: the page loads with no console error, no exception and no request beyond its own file;
hovering a known cell of the quickstart's dte_pp_um map shows that point's results.csv values;
the reproduce command shown on click, run, gives the same metrics; a screenshot is not blank.

Without chromium the test skips, unless GEARSWEEP_REQUIRE_CHROMIUM=1 (CI sets it: .ci/run
installs chromium), when a missing browser fails it.

Run as a script, it writes screenshots of reports: `python3 test_report_browser.py OUT.png
REPORT.html [--map N]` (the README's pictures).
"""

from __future__ import annotations

import base64
import csv
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def chromium_path():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


class Browser:
    """Chromium headless with the DevTools protocol on fds 3 (in) and 4 (out)."""

    def __init__(self, exe: str, width: int = 1400, height: int = 1000):
        self.profile = tempfile.mkdtemp(prefix="gearsweep-chromium-")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        args = ["--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
                "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--disable-default-apps", "--metrics-recording-only",
                f"--window-size={width},{height}", f"--user-data-dir={self.profile}", "about:blank"]
        # The browser reads the protocol on fd 3 and writes it on fd 4: bash puts the pipe
        # ends there (from fds >= 10, clear of 3 and 4) and execs it.
        import fcntl
        r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10)
        w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
        os.close(to_child_r)
        os.close(from_child_w)
        self.proc = subprocess.Popen(
            ["bash", "-c", f'exec "$0" "$@" 3<&{r} 4>&{w} {r}<&- {w}>&-', exe] + args,
            pass_fds=(r, w), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(r)
        os.close(w)
        self._buf = b""
        self._id = 0
        self.events = []
        self.session = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget",
                                 targetId=page["targetId"], flatten=True)["sessionId"]
        for domain in ("Runtime", "Log", "Network", "Page"):
            self.call(domain + ".enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def _read_message(self, timeout: float):
        deadline = time.time() + timeout
        while b"\0" not in self._buf:
            import select
            left = deadline - time.time()
            if left <= 0:
                raise TimeoutError("no message from chromium")
            r, _, _ = select.select([self._from_child], [], [], left)
            if r:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, timeout: float = 60, **params):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self.session and not method.startswith("Target."):
            msg["sessionId"] = self.session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        while True:
            m = self._read_message(timeout)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            if "method" in m:
                self.events.append(m)

    def wait_event(self, method: str, timeout: float = 60):
        for e in self.events:
            if e["method"] == method:
                return e
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = self._read_message(deadline - time.time())
            if "method" in m:
                self.events.append(m)
                if m["method"] == method:
                    return m
        raise TimeoutError(method)

    def eval(self, expr: str):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def load(self, url: str) -> float:
        """Navigates and waits for the load event and the page's own ready flag; seconds."""
        t0 = time.time()
        self.call("Page.navigate", url=url)
        self.wait_event("Page.loadEventFired")
        while not self.eval("document.body && document.body.dataset.ready === '1'"):
            if time.time() - t0 > 60:
                raise TimeoutError("the report never became ready")
            time.sleep(0.05)
        return time.time() - t0

    def mouse(self, kind: str, x: float, y: float, **kw):
        self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, **kw)

    def screenshot(self, full: bool = False) -> bytes:
        params = {"format": "png"}
        if full:
            params["captureBeyondViewport"] = True
        return base64.b64decode(self.call("Page.captureScreenshot", **params)["data"])

    def problems(self):
        """Console errors, exceptions and log errors seen so far."""
        out = []
        for e in self.events:
            m, p = e["method"], e.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append(("exception", p["exceptionDetails"].get("text", "")))
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(("console", " ".join(str(a.get("value", a.get("description", "")))
                                                 for a in p.get("args", []))))
            elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append(("log", p["entry"].get("text", "") + " " + p["entry"].get("url", "")))
        return out

    def requests(self):
        return [e["params"]["request"]["url"] for e in self.events
                if e["method"] == "Network.requestWillBeSent"]

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        os.close(self._to_child)
        os.close(self._from_child)
        shutil.rmtree(self.profile, ignore_errors=True)


def png_pixels(png: bytes):
    """(width, height, rows of RGB(A) bytes) of an 8-bit RGB/RGBA PNG (unfiltered)."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    i, idat, w, h, ctype = 8, b"", 0, 0, 0
    while i < len(png):
        n = int.from_bytes(png[i:i + 4], "big")
        kind, data = png[i + 4:i + 8], png[i + 8:i + 8 + n]
        if kind == b"IHDR":
            w, h = int.from_bytes(data[0:4], "big"), int.from_bytes(data[4:8], "big")
            assert data[8] == 8, "8-bit PNG expected"
            ctype = data[9]
        elif kind == b"IDAT":
            idat += data
        i += 12 + n
    bpp = {2: 3, 6: 4}[ctype]
    raw, stride, rows, prev = zlib.decompress(idat), w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b, c = prev[x], prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows


def distinct_colours(png: bytes, step: int = 7) -> int:
    w, h, bpp, rows = png_pixels(png)
    seen = set()
    for y in range(0, h, step):
        r = rows[y]
        for x in range(0, w, step):
            seen.add(r[x * bpp:x * bpp + 3])
    return len(seen)


def gearsweep_bin() -> str:
    b = os.environ.get("GEARSWEEP_BIN")
    if b:
        return b
    for prof in ("debug", "release"):
        p = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / prof / "gearsweep"
        if p.exists():
            return str(p)
    pytest.skip("no gearsweep binary (set GEARSWEEP_BIN)")


def test_quickstart_report_in_headless_chromium(tmp_path):
    exe = chromium_path()
    if exe is None:
        if os.environ.get("GEARSWEEP_REQUIRE_CHROMIUM") == "1":
            pytest.fail("chromium is required (GEARSWEEP_REQUIRE_CHROMIUM=1) but not installed")
        pytest.skip("SKIPPED test_quickstart_report_in_headless_chromium: no chromium")
    gs = gearsweep_bin()
    run = tmp_path / "quickstart"
    # The quickstart's maps on a coarser grid (a debug build in CI): same file, axes via --set.
    sets = ["sweep.speed_ratio={ from = 0.3, to = 1.5, steps = 16 }",
            "sweep.backlash_um={ from = 0.05, to = 50, steps = 8, scale = \"log\" }"]
    cmd = [gs, "sweep", "sweeps/quickstart.toml", "--out", str(run), "--backend", "cpu"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
    page = run / "report.html"
    assert page.is_file(), "the sweep writes report.html"
    size = page.stat().st_size
    with open(run / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    print(f"report.html: {size} bytes for {len(rows)} rows")

    b = Browser(exe)
    try:
        load_s = b.load(page.as_uri())
        render_ms = b.eval("window.gearsweepReport.renderMs")
        print(f"loaded in {load_s:.3f} s (script done at {render_ms:.0f} ms)")
        assert b.problems() == [], b.problems()
        others = [u for u in b.requests() if u != page.as_uri()]
        assert others == [], f"the page made network requests: {others}"

        # A known cell of the dte_pp_um map: the 7th speed, the 5th backlash (from results.csv).
        xs = sorted({float(r["speed_ratio"]) for r in rows})
        ys = sorted({float(r["backlash_um"]) for r in rows})
        i, j = 6, 4
        want = next(r for r in rows
                    if float(r["speed_ratio"]) == xs[i] and float(r["backlash_um"]) == ys[j])
        mi = b.eval("[...document.querySelectorAll('.panel.map')]"
                    ".findIndex(p => p.dataset.metric === 'dte_pp_um')")
        assert mi >= 0, "the quickstart's dte_pp_um map is in the page"
        box = b.eval(f"""(() => {{
            const r = document.querySelector('#map-{mi} rect.cell[data-i="{i}"][data-j="{j}"]');
            r.scrollIntoView({{block: 'center'}});
            const b = r.getBoundingClientRect();
            return [b.left + b.width / 2, b.top + b.height / 2];
        }})()""")
        b.mouse("mouseMoved", box[0], box[1])
        shown = b.eval(f"""Object.fromEntries([...document.querySelectorAll('#map-{mi} .readout tr')]
            .map(t => [t.dataset.col, t.querySelector('.v').textContent]))""")
        assert shown["point_id"] == want["point_id"]
        assert shown["dte_pp_um"] == want["dte_pp_um"], (shown["dte_pp_um"], want["dte_pp_um"])
        assert {k: shown[k] for k in want} == want, "the readout is the results.csv row, exactly"

        # The metric selector switches the map without reloading.
        before = b.eval(f"document.querySelector('#map-{mi} rect.cell[data-k=\"0\"]').getAttribute('fill')")
        b.eval(f"""(() => {{ const s = document.querySelector('#map-{mi} select.metric');
            s.value = [...s.options].find(o => o.textContent === 'regime').value;
            s.dispatchEvent(new Event('change')); }})()""")
        assert b.eval(f"document.querySelector('#map-{mi}').dataset.metric") == "regime"
        legend = b.eval(f"[...document.querySelectorAll('#map-{mi} .legend text')].map(t => t.textContent)")
        assert "single-sided impacts" in legend, legend
        assert b.eval(f"document.querySelector('#map-{mi} rect.cell[data-k=\"0\"]').getAttribute('fill')") != before

        # Click: the reproduce command, which must give the same metrics.
        b.mouse("mousePressed", box[0], box[1], button="left", clickCount=1)
        b.mouse("mouseReleased", box[0], box[1], button="left", clickCount=1)
        command = b.eval(f"document.querySelector('#map-{mi} pre.cmd').textContent")
        print("reproduce:", command)
        argv = shlex.split(command)
        assert argv[:2] == ["gearsweep", "simulate"] and "--sweep-base" in argv
        out = subprocess.run([gs] + argv[1:] + ["--json"], cwd=ROOT, check=True,
                             capture_output=True, text=True)
        got = json.loads(out.stdout)
        compared = 0
        for k, v in want.items():
            if k not in got or got[k] is None or v == "":
                continue
            if isinstance(got[k], bool):
                assert str(got[k]).lower() == v.lower(), k
            elif isinstance(got[k], (int, float)):
                assert float(got[k]) == float(v), (k, got[k], v)
            else:
                assert str(got[k]) == v, (k, got[k], v)
            compared += 1
        assert compared >= 10, f"only {compared} metrics compared"
        print(f"reproduce command: {compared} values equal to the results.csv row")

        png = b.screenshot()
        n = distinct_colours(png)
        print(f"screenshot: {len(png)} bytes, {n} distinct colours sampled")
        assert n > 50, "the screenshot is blank"
        assert b.problems() == [], b.problems()
    finally:
        b.close()


if __name__ == "__main__":
    # python3 test_report_browser.py OUT.png REPORT.html [--map N] [--hover I J]
    out, page = Path(sys.argv[1]), Path(sys.argv[2]).resolve()
    exe = chromium_path()
    br = Browser(exe, width=1300, height=760)
    try:
        t = br.load(page.as_uri())
        print(f"{page}: {page.stat().st_size} bytes, loaded in {t:.3f} s, "
              f"script done at {br.eval('window.gearsweepReport.renderMs'):.0f} ms, "
              f"problems {br.problems()}, requests {[u for u in br.requests() if u != page.as_uri()]}")
        args = sys.argv[3:]
        mi = int(args[args.index("--map") + 1]) if "--map" in args else 0
        br.eval(f"document.querySelector('#map-{mi}').scrollIntoView({{block: 'start'}}); window.scrollBy(0, -105)")
        if "--hover" in args:
            k = args.index("--hover")
            i, j = int(args[k + 1]), int(args[k + 2])
            box = br.eval(f"""(() => {{ const b = document.querySelector('#map-{mi} rect.cell[data-i="{i}"][data-j="{j}"]').getBoundingClientRect();
                return [b.left + b.width / 2, b.top + b.height / 2]; }})()""")
            br.mouse("mouseMoved", box[0], box[1])
            br.mouse("mousePressed", box[0], box[1], button="left", clickCount=1)
            br.mouse("mouseReleased", box[0], box[1], button="left", clickCount=1)
        time.sleep(0.2)
        out.write_bytes(br.screenshot())
        print(f"wrote {out}")
    finally:
        br.close()
