"""Which tf2_msgs `make setup` uses, and a check that the one found is the real type.

``python scripts/which_tf2_msgs.py which``  prints ``--packages-skip tf2_msgs`` (for colcon) when a
tf2_msgs other than this project's build is installed (a ROS 2 install), nothing otherwise,
and says on stderr which one it is.
``python scripts/which_tf2_msgs.py check``  exits 1, saying why, unless ``tf2_msgs/msg/TFMessage``
is importable and its type description has the type hash of ROS 2 Jazzy's package (so that
RViz2 and Foxglove take it for the real type); prints where it came from otherwise.
Standard library only: it runs before and after the build (docs/frames.md).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: ros2/geometry2 (jazzy) tf2_msgs/msg/TFMessage, built with rosidl (FACTS: measured)
TYPE = 'tf2_msgs/msg/TFMessage'
TYPE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def _ours(prefix: Path) -> bool:
    return prefix.resolve() == (ROOT / 'install' / 'tf2_msgs').resolve()


def installed() -> Path | None:
    """The first prefix of AMENT_PREFIX_PATH that has tf2_msgs (the ament index), or None."""
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry and (Path(entry) / 'share/ament_index/resource_index/packages/tf2_msgs').exists():
            return Path(entry)
    return None


def which() -> int:
    prefix = installed()
    if prefix is not None and not _ours(prefix):
        print(f'make setup: tf2_msgs: the installed package in {prefix}', file=sys.stderr)
        print('--packages-skip tf2_msgs')
    else:
        print('make setup: tf2_msgs: built from its interface definition (tf2_msgs_build/, '
              'ROS 2 Jazzy geometry2)', file=sys.stderr)
    return 0


def type_hash(prefix: Path) -> str:
    """The RIHS01 hash of TFMessage in the type description the generator wrote."""
    description = json.loads((prefix / 'share/tf2_msgs/msg/TFMessage.json').read_text())
    for entry in description['type_hashes']:
        if entry['type_name'] == TYPE:
            return entry['hash_string']
    raise KeyError(f'no {TYPE} in its type description')


def check() -> int:
    prefix = installed()
    try:
        if prefix is None:
            raise LookupError('no tf2_msgs on AMENT_PREFIX_PATH (source scripts/env.sh)')
        found = type_hash(prefix)
        if found != TYPE_HASH:
            raise ValueError(f'{TYPE} in {prefix} has type hash {found}, not {TYPE_HASH} '
                             "(ROS 2 Jazzy's): RViz2 and Foxglove would not read /tf")
        from tf2_msgs.msg import TFMessage  # noqa: F401  (the typesupport loads)
    except (LookupError, OSError, ValueError, KeyError, ImportError) as exc:
        print(f'make setup: tf2_msgs is not usable: {exc}', file=sys.stderr)
        return 1
    print(f'make setup: tf2_msgs {"built here" if _ours(prefix) else "installed"}, {prefix}, '
          f'{TYPE} {TYPE_HASH[:15]}...')
    return 0


if __name__ == '__main__':
    verbs = {'which': which, 'check': check}
    if len(sys.argv) != 2 or sys.argv[1] not in verbs:
        sys.exit(f'usage: {sys.argv[0]} which|check')
    sys.exit(verbs[sys.argv[1]]())
