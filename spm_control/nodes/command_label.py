"""The label of a force_command: which state it answers and which controller sent it.

The label travels as the first layout dim's label of the Float64MultiArray
(``stamp:<ns> controller:<id>``); a command typed by hand has none.
"""
from __future__ import annotations


def command_label(stamp_ns: int | None, controller_id: str) -> str:
    """Layout label of a force_command: the state it answers and who sent it."""
    head = '' if stamp_ns is None else f'stamp:{stamp_ns} '
    return f'{head}controller:{controller_id}'


def parse_command_label(msg) -> tuple[int | None, str]:
    """(stamp [ns] of the state answered or None, controller id or '') of a force_command.

    A command typed by hand (``ros2 topic pub``) has neither: it answers no state and comes
    from the anonymous controller ''.
    """
    return parse_label(msg.layout.dim[0].label if msg.layout.dim else '')


def parse_label(label: str) -> tuple[int | None, str]:
    """(stamp [ns] or None, controller id or '') of a force_command's layout label."""
    stamp, sender = None, ''
    for word in label.split():
        key, _, value = word.partition(':')
        if key == 'stamp':
            try:
                stamp = int(value)
            except ValueError:
                stamp = None
        elif key == 'controller':
            sender = value
    return stamp, sender
