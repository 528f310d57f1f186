#!/usr/bin/env bash
# Byte-for-byte regression of every case: 50 steps with a series row every step and a final
# checkpoint, headless. Run it with two builds and compare the two directories:
#   scripts/regress.sh target/release/deltafish /tmp/new
#   scripts/regress.sh /path/to/old/deltafish   /tmp/old
#   scripts/regress.sh --compare /tmp/old /tmp/new
# A restructuring that changes no result leaves series.csv, bodies.csv and the checkpoint
# identical; run.json differs only in wall times and the git revision.
set -euo pipefail
if [ "${1:-}" = "--compare" ]; then
  old=$2 new=$3 bad=0
  compgen -G "$old/*/" >/dev/null || { echo "no runs in $old"; exit 1; }
  for d in "$old"/*/; do
    c=$(basename "$d")
    for f in series.csv bodies.csv; do
      [ -f "$d/$f" ] || continue
      if cmp -s "$d/$f" "$new/$c/$f"; then echo "same    $c/$f"; else echo "DIFFERS $c/$f"; bad=1; fi
    done
    for f in "$d"/checkpoints/*.dfc; do
      [ -f "$f" ] || continue
      g="$new/$c/checkpoints/$(basename "$f")"
      name="$c/checkpoints/$(basename "$f")"
      if cmp -s "$f" "$g"; then echo "same    $name"
      elif cmp -s <(tail -n +2 "$f" | head -c -8) <(tail -n +2 "$g" | head -c -8); then
        # The JSON header line holds the resolved case's text (a new field's default, or a new
        # spelling of the same case, changes it, not the state) and the format's own fields,
        # and the last 8 bytes are the checksum of everything, that line included.
        echo "same    $name (state; the header differs)"
      else echo "DIFFERS $name"; bad=1; fi
    done
  done
  exit $bad
fi
bin=$(realpath "$1") out=$2
shift 2
cd "$(dirname "$0")/.."
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(cases/*.toml)
mkdir -p "$out"
for c in "${cases[@]}"; do
  name=$(basename "$c" .toml)
  if ! dt=$("$bin" explain "$c" 2>"$out/$name.log" | awk '$1 == "dt_s" { print $2 }') || [ -z "$dt" ]; then
    echo "$name: explain failed (see $out/$name.log)"; continue
  fi
  t_end=$(python3 -c "print(repr(50 * $dt))")
  rm -rf "${out:?}/$name"
  # A build that refuses a refined case's checkpoint (exit 2) runs it without one; the
  # comparison then covers its series and bodies.csv.
  run=("$bin" run "$c" --headless --out "$out/$name" --set "time.t_end=$t_end" --set "output.every=$dt")
  code=0
  "${run[@]}" --set "output.checkpoint_every=$t_end" >"$out/$name.log" 2>&1 || code=$?
  if [ $code = 2 ] && grep -q '^\[refinement\]' "$c"; then
    code=0
    "${run[@]}" >"$out/$name.log" 2>&1 || code=$?
  fi
  [ $code = 0 ] || { echo "$name: exit $code (see $out/$name.log)"; continue; }
  echo "$name: $(wc -l <"$out/$name/series.csv") rows"
done
