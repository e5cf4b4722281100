# Environment of every process this project starts (sourced by the Makefile, .ci/run and
# the tests).  DDS stays on loopback and uses a domain of its own unless the user set them.
# Usage: source scripts/env.sh   (from the repository root, after `make setup`)
: "${ROS_AUTOMATIC_DISCOVERY_RANGE:=LOCALHOST}"
: "${ROS_DOMAIN_ID:=57}"
export ROS_AUTOMATIC_DISCOVERY_RANGE ROS_DOMAIN_ID
_spm_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -z "${SPM_NO_VENV:-}" ] && [ -d "$_spm_root/.venv" ]; then
  # the venv must be on AMENT_PREFIX_PATH before install/setup.bash is sourced (else colcon's
  # setup cannot find the wheels' packages).
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$_spm_root/.venv:"*) ;;
    *) export AMENT_PREFIX_PATH="$_spm_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  export PATH="$_spm_root/.venv/bin:$PATH"
fi
if [ -f "$_spm_root/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_spm_root/install/setup.bash" 2>/dev/null
fi
unset _spm_root
