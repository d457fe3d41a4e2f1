#!/usr/bin/env bash
# Bad-input battery (issue 21): runs hostile-but-fair inputs through every input table and
# command of the gearsweep binary and sorts each trial into
#   clear   exit 2, the message names the expected key/option, no Rust debug text
#   unclear exit 2 (or 1) but the key/option is not named, or Rust debug text shows
#   silent  exit 0 (accepted)
#   panic   a panic (exit 101 or "panicked")
#   written a refused trial left its output behind (written-on-reject)
# Usage: tests/hardening/battery.sh [path/to/gearsweep]   (default target/debug/gearsweep)
# Prints one line per trial that is not clear, then the counts. Takes about a minute.
set -u
BIN=${1:-${CARGO_TARGET_DIR:-target}/debug/gearsweep}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
FIG06="$ROOT/sweeps/paper/fig06.toml"
GP1="$ROOT/sweeps/pairs/gp1.toml"
SMALL="$ROOT/tests/fixtures/sweep/small.toml"
declare -A N=([clear]=0 [unclear]=0 [silent]=0 [panic]=0 [written]=0)
T=0

# trial WANT OUT -- CMD...: WANT is a string the message must contain; OUT a path that must
# not exist after a refusal ("-" for none).
trial() {
  local want=$1 out=$2; shift 3
  T=$((T + 1))
  [ "$out" != - ] && rm -rf "$out"
  local err rc
  err=$("$@" 2>&1 >/dev/null); rc=$?
  local kind
  if [ $rc -eq 101 ] || grep -q "panicked" <<<"$err"; then kind=panic
  elif [ $rc -eq 0 ]; then kind=silent
  elif [ "$out" != - ] && [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" -o -f "$out" ]; then kind=written
  elif grep -qF -- "$want" <<<"$err" && ! grep -qE "untagged enum|invalid type: unit variant|Some\(|Error \{" <<<"$err"; then kind=clear
  else kind=unclear
  fi
  N[$kind]=$((N[$kind] + 1))
  if [ $kind != clear ]; then
    printf '%-8s rc=%-3s want=%-28s %s\n         %s\n' "$kind" "$rc" "$want" "$(printf '%q ' "${@:1:8}" | cut -c1-150)" "$(head -c 300 <<<"$err" | tr '\n' ' ')"
  fi
}

# --set trials on the fig06 case: each value must be refused naming the key.
sets() {
  local key=$1; shift
  for v in "$@"; do trial "$key" - -- "$BIN" simulate "$FIG06" --json --set "$key=$v"; done
}
sets pair.teeth '[4, 29]' '[18]' '"x"' '[18.5, 29]'
sets pair.module_mm -1 0 nan inf 1e-9 1e9 '"3"'
sets pair.face_width_mm -1 0 1e-9 1e9 nan
sets pair.pressure_angle_deg 0 45 -20 nan
sets pair.addendum_coeff 0 -1 5
sets pair.dedendum_coeff 0 -1
sets pair.tool_tip_radius_coeff -0.1 5
sets pair.profile_shift '[nan, 0]' '[5, 0]' '[-5, 0]'
sets pair.helix_angle_deg -1 46 nan
sets pair.center_distance_mm -1 0 10
sets pair.bore_diameter_mm '[0, 0]' '[1000, 10]' '[-5, 10]'
sets material.youngs_modulus_gpa 0 -206 1e-300 1e300 nan
sets material.poisson_ratio -0.1 0.5 nan
sets material.density_kg_m3 0 -7850 1e-300 1e300
sets dynamics.damping_ratio -0.1 1 nan
sets dynamics.natural_frequency_hz 0 -1 nan
sets operating.load_n_per_mm 0 -10 nan 1e300
sets operating.backlash_um -1 nan inf
sets operating.pinion_speed_rad_s 0 -50 nan
sets excitation.ste_amplitude_um -1 nan 1e300
sets initial.dte_um nan 1e300
sets initial.dte_velocity_mm_s nan inf
sets integration.steps_per_mesh 0 -1 3 1e9
sets integration.transient_mesh_cycles -1 '"x"'
sets integration.record_mesh_cycles 0 -1
sets integration.poincare_samples 0 -1 100000

# Case tables written into files.
case_file() { local name=$1; shift; local p="$W/$name.toml"
  sed "s|pair = \"../pairs/gp1.toml\"|pair = \"$GP1\"|" "$FIG06" >"$p"; printf '%b\n' "$@" >>"$p"; echo "$p"; }
ct() { local want=$1; shift; trial "$want" - -- "$BIN" simulate "$(case_file c$T "$@")" --json; }
ISO='[iso6336]\npitch_deviation_um = 12\nprofile_deviation_um = 10'
ct iso6336.pitch_deviation_um '[iso6336]\npitch_deviation_um = -5\nprofile_deviation_um = 10'
ct iso6336.pitch_deviation_um '[iso6336]\npitch_deviation_um = nan\nprofile_deviation_um = 10'
ct iso6336.profile_deviation_um '[iso6336]\npitch_deviation_um = 5\nprofile_deviation_um = 1e9'
ct iso6336.application_factor "$ISO\napplication_factor = 0"
ct iso6336.application_factor "$ISO\napplication_factor = -1"
ct iso6336.sigma_hlim_mpa "$ISO\nsigma_hlim_mpa = -1500"
ct iso6336.tip_relief_um "$ISO\ntip_relief_um = -3"
ct iso6336.accuracy_grade '[iso6336]\naccuracy_grade = 0'
ct iso6336.accuracy_grade '[iso6336]\naccuracy_grade = 12'
ct iso6336 '[iso6336]\npitch_deviation_um = 5'
ct iso6336 '[iso6336]\nbogus = 1'
ct modification.tip_relief_um '[modification]\ntip_relief_um = -1'
ct modification.tip_relief_um '[modification]\ntip_relief_um = 1e6'
ct modification.tip_relief_um '[modification]\ntip_relief_um = nan'
ct modification.root_relief_um '[modification]\nroot_relief_um = -2'
ct modification.tip_relief_length_mm '[modification]\ntip_relief_um = 10\ntip_relief_length_mm = -1'
ct modification.tip_relief_length_mm '[modification]\ntip_relief_um = 10\ntip_relief_length_mm = 1000'
ct modification.tip_relief_length_mm '[modification]\ntip_relief_um = 10\ntip_relief_length_mm = "medium"'
ct modification.tip_relief_um '[modification]\ntip_relief_um = [1, 2, 3]'
ct modification.relief_shape '[modification]\ntip_relief_um = 10\nrelief_shape = 2'
ct modification.relief_shape '[modification]\ntip_relief_um = 10\nrelief_shape = "cubic"'
ct modification.root_relief_length_mm '[modification]\ntip_relief_um = 20\ntip_relief_length_mm = 10\nroot_relief_um = 10\nroot_relief_length_mm = 10'
ct modification.tip_relief_um '[modification]\ntip_relief_um = [1, 2, 3]'
ct modification.tip_relief_um '[modification]\ntip_relief_um = "x"'
ct modification.relief_shape '[modification]\ntip_relief_um = 10\nrelief_shape = "cubic"'
trial system.input_shaft_damping_ratio - -- "$BIN" simulate "$GP1" --json --set operating.speed_ratio=0.8 --set system.input_shaft_damping_ratio=0.05
trial system.output_shaft_damping_ratio - -- "$BIN" simulate "$GP1" --json --set operating.speed_ratio=0.8 --set system.output_shaft_damping_ratio=0.05
trial system.bearing_damping_ratio - -- "$BIN" simulate "$GP1" --json --set operating.speed_ratio=0.8 --set system.bearing_damping_ratio=0.05
# Divergence (exit 3) must name the input to change.
ct integration.steps_per_mesh '[integration]\nsteps_per_mesh = 4'
ct stiffness.mean_n_per_um '[stiffness]\nmodel = "constant"\nmean_n_per_um = 1e300'
ct stiffness.mean_n_per_um '[stiffness]\nmodel = "constant"\nmean_n_per_um = -1'
ct stiffness.mean_n_per_um '[stiffness]\nmodel = "constant"'
ct stiffness.model '[stiffness]\nmodel = "fem"'
ct stiffness.table '[stiffness]\nmodel = "table"\ntable = "/nonexistent.csv"'
printf 'mesh_phase,position_mm,pair1_n_per_um\n0,,200\n0.5,,1e30\n' >"$W/k.csv"
ct "row 2" "[stiffness]\nmodel = \"table\"\ntable = \"$W/k.csv\""
printf 'mesh_phase,position_mm,pair1_n_per_um\n0,,200\n0.5,,-3\n' >"$W/kneg.csv"
ct "row 2" "[stiffness]\nmodel = \"table\"\ntable = \"$W/kneg.csv\""
ct excitation.ste_table '[excitation]\nste_table = "/nonexistent.csv"'
ct unknown '[bogus]\nx = 1'
ct unknown '[integration]\nbogus = 1'
ct system '[system]\nbogus = 1'
ct material '[material]\nyoungs_modulus_gpa = "steel"'

# Options of each command.
O="$W/o"
trial --load - -- "$BIN" stiffness "$GP1" --load -10
trial --load - -- "$BIN" stiffness "$GP1" --load nan
trial --load - -- "$BIN" stiffness "$GP1" --load 0
trial --samples - -- "$BIN" stiffness "$GP1" --samples -3
trial --samples - -- "$BIN" stiffness "$GP1" --samples 0
trial --samples - -- "$BIN" stiffness "$GP1" --samples 1
trial --plot "$O.txt" -- "$BIN" stiffness "$GP1" --plot "$O.txt"
trial --table - -- "$BIN" stiffness "$GP1" --table "$GP1"
trial --plot - -- "$BIN" stiffness "$GP1" --plot "$W"
trial FILE - -- "$BIN" stiffness /nonexistent.toml
trial --lanes - -- "$BIN" bench --lanes -5
trial --lanes - -- "$BIN" bench --lanes 0
trial --steps - -- "$BIN" bench --steps 7
trial --repeat - -- "$BIN" bench --repeat 0
trial --every - -- "$BIN" simulate "$FIG06" --every 0
trial --every - -- "$BIN" simulate "$FIG06" --every -2
trial --timeseries-cycles - -- "$BIN" simulate "$FIG06" --timeseries-cycles -1
trial --set - -- "$BIN" simulate "$FIG06" --set bogus=1
trial --set - -- "$BIN" simulate "$FIG06" --set 'operating.load_n_per_mm'
trial --backend - -- "$BIN" simulate "$FIG06" --backend tpu
trial --set - -- "$BIN" modes "$FIG06" --set system.bogus=1
trial --every "$W/sim" -- "$BIN" simulate "$FIG06" --out "$W/sim" --every 0

# Sweeps: a run to read, then bad options and files.
RUN="$W/run"; "$BIN" sweep "$SMALL" --backend cpu --out "$RUN" >/dev/null 2>&1
trial --stop-after-chunks "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --stop-after-chunks 0
trial --stop-after-chunks "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --stop-after-chunks -1
trial --shard "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --shard -1/4
trial --shard "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --shard 4/4
trial --shard "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --shard 0/0
trial --shard "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --shard x
trial --set "$O" -- "$BIN" sweep "$SMALL" --backend cpu --out "$O" --set sweep.bogus=1
trial --out - -- "$BIN" sweep "$SMALL" --backend cpu --out "$RUN"
trial --out - -- "$BIN" sweep "$SMALL" --backend cpu --out "$SMALL"
mkdir -p "$W/user"; echo mine >"$W/user/notes.txt"
trial --force - -- "$BIN" sweep "$SMALL" --backend cpu --out "$W/user" --force
base=$(sed '/\[\[output.map\]\]/,$d' "$SMALL")
sw() { local want=$1; shift; local p="$W/s$T.toml"; printf '%s\n%b\n' "$base" "$@" >"$p"; trial "$want" "$O" -- "$BIN" sweep "$p" --backend cpu --out "$O"; }
sw 'output.curve[0].where' '[[output.curve]]\nx = "speed_ratio"\nmetric = "dte_pp_um"\nseries = "backlash_um"\nwhere = { load_n_per_mm = 33 }'
sw 'output.curve[0]' '[[output.curve]]\nx = "speed_ratio"\nmetric = "dte_pp_um"\nseries = "backlash_um"'
sw 'output.curve[0].metric' '[[output.curve]]\nx = "speed_ratio"\nmetric = "bogus"'
sw 'output.curve[0].x' '[[output.curve]]\nx = "bogus"\nmetric = "dte_pp_um"'
sw 'output.map[1].name' '[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "dte_pp_um"\nwhere = { load_n_per_mm = 10 }\n[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "dte_pp_um"\nwhere = { load_n_per_mm = 10 }'
sw 'output.map[0]' '[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "regime"\nwhere = { load_n_per_mm = 10 }\ncolor_min = 0\ncolor_max = 1'
sw 'output.map[0]' '[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "dte_pp_um"'
sw 'output.map[0].where' '[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "dte_pp_um"\nwhere = { load_n_per_mm = 33 }'
sw 'output.map[0].y' '[[output.map]]\nx = "speed_ratio"\ny = "speed_ratio"\nmetric = "dte_pp_um"\nwhere = { load_n_per_mm = 10 }'
sw 'output.bifurcation[0].where' '[[output.bifurcation]]\nx = "speed_ratio"\nwhere = { load_n_per_mm = 33, backlash_um = 5 }'
sw 'output.bifurcation[0].x' '[[output.bifurcation]]\nx = "bogus"'
sw 'output.curve[0].speed_axis' '[[output.curve]]\nx = "backlash_um"\nmetric = "dte_pp_um"\nspeed_axis = "rpm"'
sw 'output.bifurcation[0].speed_axis' '[[output.bifurcation]]\nx = "backlash_um"\nspeed_axis = "rpm"'
sw 'output.map[0]' '[[output.map]]\nx = "speed_ratio"\ny = "backlash_um"\nmetric = "dte_pp_um"\nwhere = { load_n_per_mm = 10 }\ncolor_min = 5\ncolor_max = 1'
sw 'output.map' '[[output.map]]\nx = "speed_ratio"'
sw 'output' '[[output.bogus]]\nx = 1'
sw 'sweep' '[sweep.bogus]\nx = 1'
p="$W/p0.toml"; printf '%s\n' "$base" | sed 's/record_mesh_cycles = 20/record_mesh_cycles = 20\npoincare_samples = 0/' >"$p"
printf '[[output.bifurcation]]\nx = "speed_ratio"\nwhere = { load_n_per_mm = 10, backlash_um = 5 }\n' >>"$p"
trial integration.poincare_samples "$O" -- "$BIN" sweep "$p" --backend cpu --out "$O"
for ax in 'speed_ratio = []' 'speed_ratio = { from = 1, to = 0, steps = 5 }' 'speed_ratio = { from = 0.5, to = 1, steps = 0 }' 'backlash_um = [-1, 5]' 'load_n_per_mm = [0, 10]' 'load_n_per_mm = [1e300]' 'chunk_lanes = 0' 'speed_ratio = "fast"'; do
  key=${ax%% *}; p="$W/ax$T.toml"
  awk -v ax="$ax" -v key="$key" '/^\[sweep\]/{print; print ax; skip=1; next} skip && $1==key {next} {print}' "$SMALL" >"$p"
  trial "$key" "$O" -- "$BIN" sweep "$p" --backend cpu --out "$O"
done

# Readers of a run: curve, bifurcation, map.
R="$RUN/results.csv"
for t in results.csv poincare.csv run.json.csv chunks/x.csv c.csv; do
  trial --out - -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --out "$RUN/$t"
  trial --out - -- "$BIN" map "$R" --x speed_ratio --y backlash_um --metric dte_pp_um --where load_n_per_mm=10 --out "$RUN/$t"
  trial --out - -- "$BIN" bifurcation "$RUN" --x speed_ratio --out "$RUN/$t"
done
trial --x "$O.csv" -- "$BIN" curve "$R" --x bogus --metric dte_pp_um --out "$O.csv"
trial --metric "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric bogus --out "$O.csv"
trial --where "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --where load_n_per_mm=33 --out "$O.csv"
trial --where "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --where nonsense --out "$O.csv"
trial --reduce "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --reduce median --out "$O.csv"
trial --speed-axis "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --speed-axis mph --out "$O.csv"
trial --speed-axis "$O.csv" -- "$BIN" curve "$R" --x backlash_um --metric dte_pp_um --speed-axis rpm --out "$O.csv"
trial --speed-axis "$O.csv" -- "$BIN" bifurcation "$RUN" --x backlash_um --speed-axis rpm --out "$O.csv"
trial --mode-energy-threshold "$O.csv" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --mode-energy-threshold -0.5 --out "$O.csv"
trial --out "$O.txt" -- "$BIN" curve "$R" --x speed_ratio --metric dte_pp_um --out "$O.txt"
trial RESULTS "$O.csv" -- "$BIN" curve /nonexistent.csv --x speed_ratio --metric dte_pp_um --out "$O.csv"
trial --y "$O.csv" -- "$BIN" map "$R" --x speed_ratio --y bogus --metric dte_pp_um --out "$O.csv"
trial --where "$O.csv" -- "$BIN" map "$R" --x speed_ratio --y backlash_um --metric dte_pp_um --out "$O.csv"
trial --reduce "$O.csv" -- "$BIN" map "$R" --x speed_ratio --y backlash_um --metric regime --reduce max --out "$O.csv"
trial DIR "$O.csv" -- "$BIN" bifurcation /nonexistent --x speed_ratio --out "$O.csv"
cp -r "$RUN" "$W/nopc"; rm -f "$W/nopc/poincare.csv"
trial DIR "$O.csv" -- "$BIN" bifurcation "$W/nopc" --x speed_ratio --out "$O.csv"

# merge: shards to tamper with.
PC="$W/pc.toml"
cat >"$PC" <<EOT
pair = "$GP1"
[stiffness]
model = "constant"
mean_n_per_um = 216.4
[dynamics]
natural_frequency_hz = 4419.0
[operating]
load_n_per_mm = 18.0
backlash_um = 2.0
[excitation]
ste_amplitude_um = 1.2
[integration]
steps_per_mesh = 64
transient_mesh_cycles = 40
record_mesh_cycles = 16
poincare_samples = 8
[sweep]
speed_ratio = [0.6, 0.9, 1.2, 1.5]
chunk_lanes = 1
EOT
for k in 0 1; do
  "$BIN" sweep "$PC" --backend cpu --shard $k/2 --out "$W/sh$k" >/dev/null 2>&1
  "$BIN" sweep "$PC" --backend cpu --shard $k/2 --format parquet --out "$W/pq$k" >/dev/null 2>&1
done
tamper() { local want=$1 src=$2 cmd=$3; local b="$W/bad$T"; rm -rf "$b"; cp -r "$W/$src" "$b"; (cd "$b" && eval "$cmd")
  local first=$W/sh0; [ "$src" = pq1 ] && first=$W/pq0
  trial "$want" "$W/m$T" -- "$BIN" merge "$first" "$b" --out "$W/m$T"; }
tamper "shard 1/2" sh1 "sed -i '2s/,\([0-9]\)\([0-9]*\)\.\([0-9]\)/,\1\2.\3\3/' results.csv"
tamper "shard 1/2" sh1 "sed -i '2{s/single_sided/no_impact/;t;s/no_impact/single_sided/;t;s/double_sided/no_impact/}' results.csv"
tamper "shard 1/2" sh1 "sed -i '3s/\$/1/' poincare.csv"
tamper "poincare.csv" sh1 "rm poincare.csv"
tamper "shard 1/2" sh1 "sed -i '\$d' results.csv"
tamper "results.parquet" pq1 "python3 -c \"import sys;b=bytearray(open('results.parquet','rb').read());b[len(b)//2]^=16;open('results.parquet','wb').write(b)\""
tamper "results.csv" pq1 "cp $W/sh1/results.csv ."
tamper "manifest.json" sh1 "rm manifest.json"
tamper "manifest.json" sh1 "echo '{' > manifest.json"
trial "is one of the shard" - -- "$BIN" merge "$W/sh0" "$W/sh1" --out "$W/sh1"
trial "missing shard" "$W/mm" -- "$BIN" merge "$W/sh0" --out "$W/mm"
trial "more than once" "$W/mm" -- "$BIN" merge "$W/sh0" "$W/sh0" "$W/sh1" --out "$W/mm"
trial "--file" "$W/mm" -- "$BIN" merge "$W/sh0" "$W/sh1" --out "$W/mm" --file "$SMALL"
trial "merge DIR" "$W/mm" -- "$BIN" merge "$W/user" --out "$W/mm"

# Locks.
sleep 60 & HOLDER=$!
mkdir -p "$W/locked"
printf '{"pid": %d, "host": "%s", "started": "x", "started_unix": 0, "command": "gearsweep"}' "$HOLDER" "$(cat /proc/sys/kernel/hostname)" >"$W/locked/gearsweep.lock"
trial "--break-lock refused" - -- "$BIN" sweep "$SMALL" --backend cpu --out "$W/locked" --break-lock
trial "is being written by" - -- "$BIN" sweep "$SMALL" --backend cpu --out "$W/locked"
trial "--break-lock refused" - -- "$BIN" merge "$W/sh0" "$W/sh1" --out "$W/locked" --break-lock
kill "$HOLDER" 2>/dev/null; wait "$HOLDER" 2>/dev/null

echo "trials: $T  clear: ${N[clear]}  unclear: ${N[unclear]}  silent: ${N[silent]}  panic: ${N[panic]}  written-on-reject: ${N[written]}"
