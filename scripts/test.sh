#!/usr/bin/env bash
# The README's test command: set up (idempotent), then every test: `colcon test` for the six
# packages, `colcon test-result --verbose`, and pytest on the cross-package tests in test/.
# Exits non-zero on any failure; ends with one line "total: N passed, N failed, N skipped".
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh || exit 1
source scripts/env.sh

status=0
echo "== colcon test =="
# colcon runs `python -m pytest` in each package's source folder, which would import the source
# tree: a second copy of every numba kernel, compiled again inside the tests (94 s of the IK's
# alone). Without the working directory on sys.path the tests import the installed packages,
# built from the same source, whose kernels the set-up's warm-up compiled and cached.
export PYTHONSAFEPATH=1
rm -rf build/*/test_results build/*/pytest.xml build/test_results log/latest_test
# one colcon run: a package's tests start once its dependencies' are over (roboturb_bringup's
# last); roboturb_bringup's beside the other five's measured 233 s against 202 s in a
# clean-clone run (the package tests are CPU-bound: 343 CPU-s)
colcon test --base-paths src --event-handlers console_direct+ summary+ \
  --return-code-on-test-failure || status=1
echo "== colcon test-result --verbose =="
colcon test-result --test-result-base build --verbose || status=1
echo "== pytest test/ (cross-package, separate processes over DDS) =="
# Three test processes, each taking whole files (a module's fixtures run once): a test's graph
# mostly waits on its timers and the DDS, so one alone keeps 2 cores 47 % busy (556 s here,
# 355 s in two; three keep them 90 % busy: 203 s, 365 CPU-s). The tests that assert a
# wall-clock pace or latency (marker `realtime`) run
# after them, one at a time: beside another test's graph and a graph of the machine's own
# they fell behind. pytest's status 5 is a phase in which `-k` selected nothing.
mkdir -p build/test_results
pytest_phase() {
  python -m pytest test -p no:cacheprovider "$@"
  local rc=$?
  [ $rc -eq 0 ] || [ $rc -eq 5 ]
}
pytest_phase -n 3 --dist loadfile -m 'not realtime' \
  --junit-xml=build/test_results/workspace.xml "$@" || status=1
pytest_phase -m realtime --junit-xml=build/test_results/workspace_realtime.xml "$@" \
  || status=1
python scripts/test_totals.py build || status=1
exit $status
