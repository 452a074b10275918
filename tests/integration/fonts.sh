#!/usr/bin/env bash
# The same pictures on every machine: the nine pictures of a run, a PDF and
# an HTML report and a video come out byte for byte the same when
# fontconfig is told to resolve sans-serif (and "DejaVu Sans" itself) to
# other fonts, because the renderer loads DejaVu Sans from its file
# (render/font.c). Prints "N passed, N failed".
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
out=build/test-out/fonts
rm -rf "$out" && mkdir -p "$out/normal" "$out/other" "$out/fc-cache"
pass=0; failn=0
ok() { if [ "$1" = 0 ]; then pass=$((pass + 1)); else failn=$((failn + 1)); echo "FAIL $2"; fi; }
[ -x build/tests/test_render ] && [ -x build/cranesim ] || { echo "build first"; echo "0 passed, 1 failed"; exit 1; }
# a fontconfig that resolves sans-serif and "DejaVu Sans" itself to other
# installed fonts (DejaVu Sans Mono / Math TeX Gyre, DejaVu Serif)
cat > "$out/other.conf" <<CONF
<?xml version="1.0"?>
<!DOCTYPE fontconfig SYSTEM "fonts.dtd">
<fontconfig>
  <dir>/usr/share/fonts</dir>
  <cachedir>$root/$out/fc-cache</cachedir>
  <match target="pattern">
    <test name="family"><string>sans-serif</string></test>
    <edit name="family" mode="prepend" binding="strong"><string>DejaVu Sans Mono</string></edit>
  </match>
  <match target="pattern">
    <test name="family"><string>DejaVu Sans</string></test>
    <edit name="family" mode="prepend" binding="strong"><string>DejaVu Serif</string></edit>
  </match>
</fontconfig>
CONF
# the configuration takes effect (else the comparison proves nothing)
m1=$(FONTCONFIG_FILE="$root/$out/other.conf" fc-match -f '%{family}' sans-serif)
m2=$(FONTCONFIG_FILE="$root/$out/other.conf" fc-match -f '%{family}' 'DejaVu Sans')
not_sans() { case "$1" in "DejaVu Sans" | "DejaVu Sans,"* | "") return 1 ;; *) return 0 ;; esac; }
not_sans "$m1"; ok $? "other.conf: sans-serif is '$m1', not DejaVu Sans"
not_sans "$m2"; ok $? "other.conf: DejaVu Sans is '$m2', another font"
spec="$out/short.json"
build/cranesim example | python3 -c 'import json,sys; s=json.load(sys.stdin); s["simulation"]["t_end"]=2.0; json.dump(s,sys.stdout)' > "$spec"
make_all() { # dir [env...]
  local dir=$1; shift
  env "$@" build/tests/test_render render_all_pictures > "$dir/test.log" 2>&1
  for n in initial final configurations trajectory z drives supports base profiles; do
    cp "build/test-out/$n.png" "$dir/$n.png" 2>/dev/null
  done
  env "$@" build/cranesim report "$spec" -o "$dir/report.pdf" > /dev/null 2>&1
  env "$@" build/cranesim report "$spec" -o "$dir/report.html" > /dev/null 2>&1
  env "$@" build/cranesim animate "$spec" -o "$dir/run.mp4" --size 320x240 --fps 10 > /dev/null 2>&1
}
make_all "$out/normal"
make_all "$out/other" FONTCONFIG_FILE="$root/$out/other.conf"
for f in initial final configurations trajectory z drives supports base profiles; do
  cmp -s "$out/normal/$f.png" "$out/other/$f.png"; r=$?
  [ -s "$out/normal/$f.png" ] || r=1
  ok $r "$f.png differs under other.conf"
done
for f in report.pdf report.html run.mp4; do
  cmp -s "$out/normal/$f" "$out/other/$f"; r=$?
  [ -s "$out/normal/$f" ] || r=1
  ok $r "$f differs under other.conf"
done
# the PDF names the embedded font: DejaVu Sans (a subset), nothing else
if command -v pdffonts >/dev/null; then
  fonts=$(pdffonts "$out/other/report.pdf" 2>/dev/null | tail -n +3 | awk '{print $1}' | sed 's/^[A-Z]*+//' | sort -u | tr '\n' ' ')
  case "$fonts" in "DejaVuSans DejaVuSans-Bold "|"DejaVuSans-Bold DejaVuSans ") r=0 ;; *) r=1 ;; esac
  ok $r "report fonts: $fonts"
fi
echo "$pass passed, $failn failed"
[ "$failn" = 0 ]
