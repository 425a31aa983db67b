#!/usr/bin/env bash
# The capture set of a house rebuild: every command's output, the files it writes and its exit
# code, written by one `sweep` binary into one folder, so that two binaries (before and after a
# rebuild) can be compared with compare.py. Usage: capture.sh SWEEP_BINARY OUT_DIR
# OUT_DIR is emptied first. Commands run with OUT_DIR as working folder (so relative paths in
# messages are the same for both binaries); study files are copied in.
set -u
# The binary runs as `sweep` (its --help names it so) from OUT_DIR.bin/.
out=$2; rm -rf "$out.bin"; mkdir -p "$out.bin"; cp "$1" "$out.bin/sweep"; bin=$(readlink -f "$out.bin/sweep")
repo=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$out"; mkdir -p "$out"; out=$(readlink -f "$out"); cd "$out"
mkdir -p files cmd
cp "$repo"/sweeps/*.yaml files/
n=0
# c NAME ARGS...: run the binary, keep stdout, stderr and the exit code.
c() {
  local name=$1; shift
  n=$((n + 1))
  "$bin" "$@" >"cmd/$name.out" 2>"cmd/$name.err"; echo $? >"cmd/$name.rc"
}
w() { cat >"files/$1"; }

c version --version
c help --help
for s in simulate modes campbell run slurm plan optimize bench sensitivity plot report params help; do
  c "help-$s" "$s" --help
done
c params params
c params-json params --json

# One case, both modes, a case file, the time series, overrides and their errors.
c simulate simulate
c simulate-json simulate --json
c simulate-fixed-json simulate --json --set periodic_steady_state=false --set settle_s=0.3 --set window_s=0.2
c simulate-orders simulate --json --orders 1,2,fluct,mesh
c simulate-out simulate --out sim --every 20
c simulate-startup simulate --json files/start-up.yaml
c simulate-runup simulate --json --set window_s=1.0 files/run-up.yaml
c simulate-validation simulate --json files/validation.yaml
c simulate-bad-name simulate --set flywheel_inertia=0.2
c simulate-bad-range simulate --set flywheel_inertia_kgm2=-1
c simulate-bad-tol simulate --set steady_tol=0
c simulate-bad-dt simulate --set dt_s=0.01
c simulate-bad-periods simulate --set max_settle_periods=0.5
c simulate-bad-bool simulate --set periodic_steady_state=maybe
c modes modes
c modes-json modes --json
c modes-set modes --json --set support_span_mm=60
c campbell campbell --out campbell --speeds 500:3000:50

# Sweeps: plans of every shipped file, a small run, its figures and report, a Sobol run.
for f in small monte-carlo paper-factorial sobol-sensitivity speed-sweep; do
  c "plan-$f" plan --threads 1 "files/$f.yaml"
done
c run-small run -q --threads 2 files/small.yaml --out small
c run-small-again run -q files/small.yaml --out small
c run-small-resume run -q --resume files/small.yaml --out small
c plot-small plot small
c report-small report small
w sobol.yaml <<'Y'
name: sobol16
seed: 3
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}
design:
  sobol:
    samples: 16
    saltelli: true
    variables:
      flywheel_inertia_kgm2: {min: 0.1, max: 0.3}
      backlash_mm: {min: 0.1, max: 0.2}
      axis_offset_mm: {min: 20, max: 60}
output: {dir: sobol16}
Y
c run-sobol run -q files/sobol.yaml
c sensitivity-sobol sensitivity --resamples 200 sobol16
c plot-sobol plot sobol16
c report-sobol report sobol16
w fixed.yaml <<'Y'
name: fixed
seed: 1
base: {torque_nm: 40}
simulation: {periodic_steady_state: false, settle_s: 0.2, window_s: 0.1, dt_s: 2.0e-5}
design:
  latin_hypercube:
    samples: 5
    variables:
      speed_rpm: {min: 1000, max: 2000}
      support_span_mm: {min: 50, max: 90}
output: {dir: fixed, part_points: 2}
Y
c plan-fixed plan files/fixed.yaml
c run-fixed run -q files/fixed.yaml
c run-fixed-shard run -q files/fixed.yaml --out fixed-shard --shard 1/3
c slurm slurm --shards 2 --time 01:00:00 --partition short files/small.yaml --out slurm-out
c campbell-with campbell --out campbell-with --speeds 1000:2000:250 --with fixed --signal pinion_torsion

# Optimisations: the paper's GA and NSGA-II over two operating points, figures and reports.
w ga.yaml <<'Y'
name: ga-small
algorithm: paper
population: 8
generations: 4
stall_generations: 2
seed: 5
variables:
  flywheel_inertia_kgm2: [0.1, 0.3]
  backlash_mm: ~
objectives: {reducer_torsion_deg: 1, support_accel_rms_ms2: 2}
simulation: {dt_s: 1.0e-5}
operating_point: {torque_nm: 50, speed_rpm: 1500}
Y
w nsga.yaml <<'Y'
name: nsga-small
algorithm: nsga2
population: 8
generations: 3
seed: 2
combine: worst
variables:
  support_span_mm: [40, 120]
  axis_offset_mm: [20, 60]
objectives: {reducer_planar_m: 1, mesh_force_amp_n: 1}
base: {fluct_torque_nm: 5}
simulation: {dt_s: 1.0e-5, steady_tol: 1.0e-6}
operating_points:
  - {torque_nm: 50, speed_rpm: 1500}
  - {torque_nm: 20, speed_rpm: 1200}
Y
c optimize-ga optimize -q files/ga.yaml --out ga
c optimize-ga-again optimize -q files/ga.yaml --out ga
c plot-ga plot ga
c report-ga report ga
c optimize-nsga optimize -q files/nsga.yaml --out nsga
c plot-nsga plot nsga
c report-nsga report nsga
c plot-sim plot sim
c report-sim report sim

# Bad study files: their messages and exit codes.
bad() { w "$1.yaml"; c "bad-$1" "${@:2}" "files/$1.yaml"; }
bad sweep-misspelt plan <<'Y'
name: sweep-misspelt
design:
  full_factorial:
    flywheel_inertia: {min: 0.1, max: 0.3, levels: 3}
Y
bad sweep-range plan <<'Y'
name: sweep-range
design:
  full_factorial:
    backlash_mm: {min: -0.1, max: 0.3, levels: 3}
Y
bad sweep-sim-var plan <<'Y'
name: sweep-sim-var
design:
  full_factorial:
    dt_s: {values: [1.0e-5, 2.0e-5]}
Y
bad sweep-sim-bad plan <<'Y'
name: sweep-sim-bad
simulation: {steady_tol: -1}
design:
  full_factorial:
    backlash_mm: {values: [0.1]}
Y
bad sweep-sim-key plan <<'Y'
name: sweep-sim-key
simulation: {steady_tolerance: 1.0e-6}
design:
  full_factorial:
    backlash_mm: {values: [0.1]}
Y
bad sweep-base plan <<'Y'
name: sweep-base
base: {support_span_mm: 1.0e6}
design:
  full_factorial:
    backlash_mm: {values: [0.1]}
Y
bad sweep-nan plan <<'Y'
name: sweep-nan
design:
  full_factorial:
    backlash_mm: {values: [.nan]}
Y
bad sweep-out run <<'Y'
name: sweep-out
design:
  full_factorial:
    backlash_mm: {values: [0.1]}
output: {dir: files/small.yaml}
Y
bad ga-misspelt optimize <<'Y'
algorithm: paper
populaton: 8
Y
bad ga-var optimize <<'Y'
variables: {dt_s: [1.0e-5, 2.0e-5]}
Y
bad ga-range optimize <<'Y'
variables: {backlash_mm: [0.1, 50]}
Y
bad ga-objective optimize <<'Y'
objectives: {reducer_torsion: 1}
Y
bad ga-op optimize <<'Y'
variables: {torque_nm: [10, 60]}
operating_point: {torque_nm: 50}
Y
bad ga-sim optimize <<'Y'
simulation: {dt_s: 0.01}
Y
bad ga-nan optimize <<'Y'
variables: {backlash_mm: [.nan, 0.2]}
Y
bad ga-out optimize <<'Y'
population: 4
generations: 1
Y
c bad-ga-out-2 optimize -q files/ga.yaml --out small
c bad-sim-case simulate files/sweep-misspelt.yaml
c bad-sens sensitivity small
c bad-plot plot files

# The Python package's share (the installed `drivesweep`), when asked for.
if [ -n "${CAPTURE_PYTHON:-}" ]; then python3 "$repo/tools/capture/python_api.py" py; fi
echo "$n commands captured in $out"
