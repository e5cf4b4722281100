"""results_page: a tool writes its measured tables into one named section of docs/results.md.

A section is the text between two markers on lines of their own::

    <!-- results:bench -->
    ## make bench
    ...
    <!-- /results:bench -->

:func:`replace_section` swaps what lies between them (markers kept) and leaves every other byte
of the page unchanged; a page without the section gets it appended at its end.  A marker
missing its partner, given twice or closing before it opens is an error that names the page
and the marker: nothing is written.  :func:`write_section` does it on a file atomically (a
temporary file in the same folder, then a rename), so a page is never half written.

A tool records a :class:`Measurement` when it starts (date, machine, load, command line) and
ends with ``measurement.write(page, name, title, body)``: the section's heading, then the
machine, the UTC date, the 1-minute load average at start and at end, the command, and the
tool's own text (its tables).  ROS-free.
"""
from __future__ import annotations

import os
import platform
import re
import shlex
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

NAME_RE = re.compile(r'^[a-z0-9][a-z0-9_-]*$')


class ResultsPageError(ValueError):
    """A page whose markers do not delimit exactly one section, or a bad section name."""


def markers(name: str) -> tuple[str, str]:
    """Return the opening and closing marker lines of section ``name``."""
    if not NAME_RE.match(name):
        raise ResultsPageError(f'section name must match {NAME_RE.pattern}, got {name!r}')
    return f'<!-- results:{name} -->', f'<!-- /results:{name} -->'


def _marker_lines(text: str, marker: str) -> list[int]:
    """Offsets of the lines of ``text`` that are exactly ``marker`` (trailing blanks allowed)."""
    return [m.start() for m in re.finditer(r'^' + re.escape(marker) + r'[ \t]*$', text, re.M)]


def replace_section(text: str, name: str, body: str, where: str = 'the page') -> str:
    """Return ``text`` with section ``name``'s content replaced by ``body``.

    Everything before the opening marker's line and from the closing marker's line on is kept
    byte for byte.  A missing section is appended (after a blank line).  Raises
    :class:`ResultsPageError` when the markers are unpaired, repeated or out of order.
    """
    opening, closing = markers(name)
    body = body.rstrip('\n') + '\n'
    starts, ends = _marker_lines(text, opening), _marker_lines(text, closing)
    if not starts and not ends:
        sep = ('' if not text or text.endswith('\n\n')
               else '\n' if text.endswith('\n') else '\n\n')
        return f'{text}{sep}{opening}\n{body}{closing}\n'
    if len(starts) != 1 or len(ends) != 1:
        raise ResultsPageError(
            f'{where}: section {name!r} needs exactly one {opening} and one {closing}, '
            f'found {len(starts)} and {len(ends)}; nothing written')
    if ends[0] < starts[0]:
        raise ResultsPageError(f'{where}: {closing} comes before {opening}; nothing written')
    content_start = text.index('\n', starts[0]) + 1
    return text[:content_start] + body + text[ends[0]:]


def write_section(path, name: str, body: str) -> None:
    """Replace (or append) section ``name`` of the markdown file ``path``, atomically.

    A missing file is created holding the section only; the file's mode is kept.
    """
    path = Path(path)
    text = path.read_text() if path.exists() else ''
    new = replace_section(text, name, body, where=str(path))
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else '.',
                               prefix=f'.{path.name}.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'w') as f:
            f.write(new)
        if path.exists():
            os.chmod(tmp, path.stat().st_mode & 0o7777)
        else:
            os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def cpu_model(cpuinfo: str = '/proc/cpuinfo') -> str | None:
    """Return the CPU's model name from ``cpuinfo`` (Linux), or None where there is none."""
    try:
        with open(cpuinfo) as f:
            for line in f:
                key, _, value = line.partition(':')
                if key.strip() == 'model name' and value.strip():
                    return value.strip()
    except OSError:
        return None
    return None


def machine() -> str:
    """Return a one-line description of this machine: CPUs, model, OS, Python."""
    model = cpu_model()
    cpus = f'{os.cpu_count()} CPUs' + (f' ({model})' if model else '')
    return (f'{cpus}, {platform.machine()}, {platform.system()} {platform.release()}, '
            f'Python {platform.python_version()}')


def load_1min() -> float | None:
    """Return the 1-minute load average, or None where the OS has none."""
    try:
        return round(os.getloadavg()[0], 2)
    except (OSError, AttributeError):
        return None


def command_line(args=None, prog: str | None = None) -> str:
    """Return the command line: ``prog`` (default this executable's base name), then ``args``.

    ``args`` defaults to this process's arguments (``sys.argv[1:]``).
    """
    prog = Path(sys.argv[0]).name if prog is None else prog
    args = sys.argv[1:] if args is None else list(args)
    return ' '.join([prog, shlex.join(args)]) if args else prog


@dataclass
class Measurement:
    """What a results section says about its run: taken at start, completed by :meth:`write`."""

    command: str = field(default_factory=command_line)
    started: float = field(default_factory=time.time)
    load_start: float | None = field(default_factory=load_1min)
    machine: str = field(default_factory=machine)

    def header(self, title: str, load_end: float | None = None, ended: float | None = None) -> str:
        """Return the section's heading and its machine, date, load and command lines."""
        ended = time.time() if ended is None else ended
        start, end = time.gmtime(self.started), time.gmtime(ended)
        end_fmt = '%H:%M' if end[:3] == start[:3] else '%Y-%m-%d %H:%M'
        return '\n'.join([
            f'## {title}', '',
            f'- machine: {self.machine}',
            f'- date: {time.strftime("%Y-%m-%d %H:%M", start)} to '
            f'{time.strftime(end_fmt, end)} UTC',
            f'- load (1-minute average): {self.load_start} at start, {load_end} at end',
            f'- command: `{self.command}`', ''])

    def write(self, page, name: str, title: str, body: str) -> None:
        """Write section ``name`` of ``page``: :meth:`header`, then ``body``."""
        text = self.header(title, load_1min()) + '\n' + body.strip('\n') + '\n'
        write_section(page, name, text)


def add_option(ap) -> None:
    """Add ``--results-page PATH`` to the argparse parser ``ap`` (default: write no page)."""
    ap.add_argument('--results-page', default=None, metavar='PATH',
                    help='also write this run\'s tables into its section of this markdown '
                         'page (make passes docs/results.md); default: no page')


def check_page(path, name: str) -> None:
    """Raise :class:`ResultsPageError` now if section ``name`` of ``path`` could not be written.

    A tool checks its page before it runs, so a bad marker costs no measurement.
    """
    path = Path(path)
    if path.exists():
        replace_section(path.read_text(), name, '', where=str(path))
    folder = path.parent if str(path.parent) else Path('.')
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise ResultsPageError(f'{path}: folder {str(folder)!r} is not a writable folder')


def check_option(ap, ns, name: str) -> None:
    """``ap.error`` (exit 2) with the reason when ``ns.results_page`` cannot take ``name``."""
    if ns.results_page:
        try:
            check_page(ns.results_page, name)
        except ResultsPageError as exc:
            ap.error(f'--results-page: {exc}')
