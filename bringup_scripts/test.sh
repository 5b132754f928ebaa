#!/usr/bin/env bash
# The test suite: sets up when needed, lints with ruff, then runs pytest.
#   bringup_scripts/test.sh                 everything
#   bringup_scripts/test.sh -k impact       any pytest arguments pass through
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/bringup_scripts/setup.sh"
# shellcheck disable=SC1091
source "$root/bringup_scripts/env.sh"
cd "$root"
echo "test: ruff check"
ruff check hydraulic_sim_pkg hydraulic_msgs_py tests bringup_scripts
echo "test: pytest (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery range $ROS_AUTOMATIC_DISCOVERY_RANGE)"
set +e
python -m pytest -q -p no:cacheprovider --durations=30 "$@" tests
rc=$?
set -e
if [ $rc = 5 ]; then echo "test: pytest collected no tests" >&2; exit 1; fi
exit $rc
