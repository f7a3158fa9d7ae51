#!/usr/bin/env bash
# test_report_render.sh: the report page renders in headless Chromium with every figure
# visible. Makes a page with test_stage_report (GP_REPORT_KEEP), then (1) --dump-dom of a copy
# with a tiny inline script that lists each <img>'s naturalWidth after load: every image must
# have loaded (naturalWidth > 0) and there must be as many as the page has figures; (2) a
# screenshot that must not be blank (more than one colour in its rows). Skips with a message
# where chromium is not installed. Usage: test_report_render.sh TEST_STAGE_REPORT_BINARY
set -u
BIN=$1
CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$CHROMIUM" ]; then
  echo "SKIP: chromium is not installed (apt-get install chromium)"
  exit 0
fi
T=$(mktemp -d /tmp/gp-render-XXXXXX)
trap 'rm -rf "$T"' EXIT
GP_REPORT_KEEP="$T/page.html" "$BIN" >"$T/stage.log" 2>&1 || { cat "$T/stage.log"; exit 1; }
[ -s "$T/page.html" ] || { echo "FAIL: no page written"; exit 1; }
chrome() {
  timeout 120 "$CHROMIUM" --headless --no-sandbox --disable-gpu --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run --user-data-dir="$T/profile" \
    --window-size=1200,3000 "$@" 2>>"$T/chromium.log"
}
python3 - "$T/page.html" "$T/probe.html" <<'PY'
import sys
page = open(sys.argv[1], encoding="utf-8").read()
probe = ("<script>window.addEventListener('load',function(){var o=[];"
         "document.querySelectorAll('img').forEach(function(i){o.push(i.getAttribute('data-file')"
         "+' '+i.naturalWidth+' '+i.naturalHeight)});var p=document.createElement('pre');"
         "p.id='gp-probe';p.textContent=o.join('\\n');document.body.appendChild(p)});</script>")
open(sys.argv[2], "w", encoding="utf-8").write(page.replace("</body>", probe + "</body>"))
PY
chrome --virtual-time-budget=10000 --dump-dom "file://$T/probe.html" >"$T/dom.html"
chrome --screenshot="$T/shot.png" "file://$T/page.html" >/dev/null
python3 - "$T/page.html" "$T/dom.html" "$T/shot.png" <<'PY'
import re, struct, sys, zlib
page, dom, shot = open(sys.argv[1]).read(), open(sys.argv[2]).read(), sys.argv[3]
figures = len(re.findall(r"<figure ", page))
m = re.search(r'<pre id="gp-probe">(.*?)</pre>', dom, re.S)
if not m:
    sys.exit("FAIL: the probe did not run (no gp-probe in the DOM dump)")
rows = [r.split() for r in m.group(1).strip().splitlines() if r.strip()]
print(f"  {figures} figures, {len(rows)} images: " + ", ".join(f"{r[0]} {r[1]}x{r[2]}" for r in rows))
if figures < 3 or len(rows) != figures:
    sys.exit(f"FAIL: {len(rows)} images for {figures} figures")
bad = [r[0] for r in rows if int(r[1]) <= 0 or int(r[2]) <= 0]
if bad:
    sys.exit("FAIL: images not loaded: " + ", ".join(bad))
# the screenshot: a PNG whose decoded rows are not all one colour
data = open(shot, "rb").read()
if data[:8] != b"\x89PNG\r\n\x1a\n":
    sys.exit("FAIL: no screenshot")
pos, idat, w, h = 8, b"", 0, 0
while pos < len(data):
    n, kind = struct.unpack(">I4s", data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    if kind == b"IHDR":
        w, h = struct.unpack(">II", body[:8])
    elif kind == b"IDAT":
        idat += body
    pos += 12 + n
raw = zlib.decompress(idat)
stride = len(raw) // h
distinct = len({raw[i * stride + 1:(i + 1) * stride] for i in range(0, h, 7)})
print(f"  screenshot {w}x{h}, {distinct} distinct sampled rows")
if distinct < 20:
    sys.exit("FAIL: the screenshot is blank")
print("ok: every figure loaded and the page is not blank")
PY
