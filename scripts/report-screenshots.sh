#!/usr/bin/env bash
# Screenshots of a dicurve report, one per section, for a person to look at (not a CI test).
#
#   scripts/report-screenshots.sh OUT/report.html [SHOTS_DIR] [WIDTH]
#
# Needs Chromium (Debian: apt-get install chromium) and python3. Each <h2> section of the report
# is cut into a page of its own (same <head>, so the same styles) and rendered headless at WIDTH
# px (default 1300) into SHOTS_DIR (default: report-shots beside the report), as
# NN-<section id>.png. The report references nothing outside itself, so the pages load offline.
set -euo pipefail
report=${1:?usage: $0 OUT/report.html [SHOTS_DIR] [WIDTH]}
shots=${2:-$(dirname "$report")/report-shots}
width=${3:-1300}
browser=$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)
if [ -z "$browser" ]; then
  echo "no Chromium found: apt-get install chromium" >&2
  exit 2
fi
mkdir -p "$shots"
python3 - "$report" "$shots" <<'PY'
import re, sys, os
report, shots = sys.argv[1], sys.argv[2]
html = open(report, encoding="utf-8").read()
body = html.index("<body>") + len("<body>")
head = html[:body]
starts = [m.start() for m in re.finditer(r"<h2[ >]", html)]
ends = starts[1:] + [html.index("</body>")]
parts = [("00-top", html[body:starts[0]] if starts else html[body:])]
for k, (a, b) in enumerate(zip(starts, ends), 1):
    m = re.match(r'<h2 id="([^"]+)"', html[a:])
    name = m.group(1) if m else re.sub(r"[^a-z0-9]+", "-", re.sub("<.*?>", "", html[a:html.index("</h2>", a)]).lower()).strip("-")
    parts.append((f"{k:02d}-{name}", html[a:b]))
for name, part in parts:
    with open(os.path.join(shots, name + ".html"), "w", encoding="utf-8") as f:
        f.write(head + part + "</body></html>\n")
    print(name)
PY
for page in "$shots"/*.html; do
  png=${page%.html}.png
  # tall enough for the longest section; the page is cut to one section, so it starts at its top
  "$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars \
    --window-size="$width,2400" --screenshot="$png" "file://$(realpath "$page")" >/dev/null 2>&1
  echo "wrote $png"
done
