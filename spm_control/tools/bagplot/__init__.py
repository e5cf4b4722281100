"""plot: signals, metrics and the paper's figures from a rosbag2 bag of the graph (no ROS needed).

One module per job (docs/architecture.md, "Rooms of one job"): ``bag`` (reading a bag into
:class:`BagSignals`), ``figures``, ``tables``, ``animation`` and ``cli`` (the ``plot``
executable, whose ``--help`` says what it writes).  This package offers their public names.
"""
from .animation import animate_run, frame_times
from .bag import BagSignals, read_bag, topic_row
from .cli import main
from .figures import plot_comparison, plot_contact, plot_run
from .tables import PRESS_KEYS, markdown_table, metric_cells, metrics_table, press_table

__all__ = ['animate_run', 'frame_times', 'BagSignals', 'read_bag', 'topic_row', 'main',
           'plot_comparison', 'plot_contact', 'plot_run', 'PRESS_KEYS', 'markdown_table',
           'metric_cells', 'metrics_table', 'press_table']
