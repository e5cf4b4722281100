"""The ROS interface of the graph as data: topics, services, actions, executables, without ROS.

One row per topic (name, type, writer QoS, publisher, readers, rate, content), per service, per
action and per executable.  From these tables the pages of ``docs/`` are generated
(``python -m spm_control.tools.docs_tables --write``), a fast test keeps the pages equal to them, a
ROS test starts the composed graph and checks that every topic and service it has is here
with the same type and writer QoS (and that every row of a node it runs is there), and a
test checks the executables against ``setup.py``.  The nodes create their publishers and
subscriptions from the rows by name (``spm_control.nodes.qos``: type, writer and reader QoS),
and a fast test fails on one that is not a row.  Adding a topic is adding one ``Topic``.

Names are relative (a namespace or a remap moves them all) except ``/clock``.
"""
from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class Qos:
    """A QoS profile as the graph writes it: reliability, durability, history depth."""

    reliability: str = 'reliable'      # reliable | best_effort
    durability: str = 'volatile'       # volatile | transient_local
    depth: int = 10

    def __str__(self) -> str:
        words = [self.reliability.replace('_', ' ')]
        if self.durability != 'volatile':
            words.append(self.durability.replace('_', ' '))
        return ', '.join(words + [f'depth {self.depth}'])


#: the profiles of the graph; spm_control.nodes.qos makes rclpy's QoSProfiles of these
SENSOR = Qos('best_effort', depth=1)                 # what a 1 kHz loop reads
STREAM = Qos(depth=1000)                             # what the 1 kHz streams are written with
RELIABLE = Qos()                                     # requests, low-rate topics
STATUS = Qos(durability='transient_local', depth=1)  # latched: the newest to a late reader
LOCKSTEP = Qos(durability='transient_local', depth=1000)   # a lockstep graph: a complete bag
REFERENCE = STATUS                                   # the latched trajectory segment
TF = Qos(depth=100)                                  # tf2_ros's /tf profile
TF_STATIC = STATUS                                   # /tf_static, robot_description: latched
LOCKSTEP_READ = RELIABLE                             # the loop's readers in a lockstep graph

#: who else reads: 'user' (you, a script, ``ros2 topic``), 'all' (any node or tool)
USER = 'user'
#: the publisher of a topic every node of the graph publishes (/diagnostics)
EVERY_NODE = 'every node'


@dataclasses.dataclass(frozen=True)
class Topic:
    """One topic: ``lockstep`` is the writer's QoS in a lockstep graph when it differs."""

    name: str
    type: str
    publisher: str                     # node name, or 'user'
    readers: tuple
    qos: Qos
    rate: str
    content: str
    lockstep: Qos | None = None        # plant mode:=lockstep, others feedback_reliable:=true
    read: Qos | None = None            # the loop's readers, when not the writer's profile
    pub: str = ''                      # a user's input: the `ros2 topic pub` line that works
    lockstep_read: Qos | None = None   # the loop's readers in a lockstep graph, when not `qos`
    recorded: bool = True              # in the recorder's default `topics` (spm_recorder)


LOOP_READ = 'the loop reads best effort, depth 1 (newest wins)'

TOPICS: tuple[Topic, ...] = (
    Topic('joint_states', 'sensor_msgs/msg/JointState', 'spm_plant',
          ('spm_controller', 'spm_kinematics', 'spm_visualizer', 'all'), STREAM,
          '`rate_hz` (1 kHz)', 'names `a1 a2 a3`; position = measured strokes [m], velocity '
          '[m/s], effort = applied thrust [N]; stamp = sim time (0 at a run\'s start); '
          '`header.frame_id` empty: the run is `plant_status.run_id` ([runs](#plant-runs))',
          LOCKSTEP, SENSOR,
          lockstep_read=LOCKSTEP_READ),
    Topic('force_command', 'std_msgs/msg/Float64MultiArray', 'spm_controller', ('spm_plant',),
          STREAM, 'one per `joint_states`', '3 thrusts [N], never beyond `force_limit`, never '
          'NaN; `layout.dim[0].label` = `stamp:<ns> controller:<id>` (the state it answers, '
          'the sender); a command without it (typed by hand) is obeyed when no controller '
          'drives the plant', LOCKSTEP, SENSOR, lockstep_read=LOCKSTEP_READ),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'spm_plant', ('all',), RELIABLE,
          '`clock_rate_hz` (100 Hz of sim time)', 'sim time (`publish_clock`); always the '
          'last one at `stop_time`', LOCKSTEP),
    Topic('plant_status', 'spm_interfaces/msg/PlantStatus', 'spm_plant', ('spm_visualizer',
          'spm_controller', 'spm_kinematics', 'all'), STATUS,
          '`status_rate_hz` (1 Hz of wall time), on reset', '`steps`, `fresh_steps` '
          '(steps that had a command answering their state), `braked_steps`, '
          '`missed_fraction` (of the unbraked steps), `brake`, `sim_time` [s] (what '
          '`case_study` waits on), `mode`, `run_id`, `owner` (the controller in charge), '
          '`refused_foreign`, `refused_controllers`, `handovers`, `timeouts`, `resets`, '
          '`stale`, `commands`, `refused`, `resends`, `published`, `last_published_time`, '
          '`latency_ms_p50`/`latency_ms_p99` (wall time from a state to its command, last '
          '20 000 commands), `latency_window`; the contact: `environment`, `plane_point`, '
          '`plane_normal`, `contact_force` (the true force on the tip, base frame [N]), '
          '`contact_force_peak` (the largest \\|F\\| on the tip since the last status [N]), '
          '`contact_depth` [m], `in_contact`, `sensor_fault`'),
    Topic('tool_wrench', 'geometry_msgs/msg/WrenchStamped', 'spm_plant',
          ('spm_controller', 'spm_visualizer', 'all'), STREAM, 'with every `joint_states`',
          'the simulated force/torque sensor at the tool flange: the wrench the contact of the '
          "tool's tip exerts, frame `spm_tool` [N, N m] (`sensor_noise`, `sensor_bias`); "
          'stamped as its state ([interaction](interaction.md))', LOCKSTEP, SENSOR,
          lockstep_read=LOCKSTEP_READ),
    Topic('contact_force_setpoint', 'std_msgs/msg/Float64', USER, ('spm_controller',),
          RELIABLE, 'any', "C4's desired contact force along the plane's normal [N]; 0 = "
          'pure impedance ([C4](c4.md)); the one in force is echoed (`controller_status`, '
          '`controller_state`)',
          pub='ros2 topic pub --once -w 1 /contact_force_setpoint std_msgs/msg/Float64 '
          '"{data: 20.0}"'),
    Topic('setpoint', 'geometry_msgs/msg/Vector3', USER, ('spm_commander', 'spm_visualizer'),
          RELIABLE, 'any', 'target phi [rad] (x, y, z = phi_x, phi_y, phi_z)',
          pub='ros2 topic pub --once -w 2 /setpoint geometry_msgs/msg/Vector3 '
          '"{x: -0.2618, y: -0.2618, z: -0.2618}"'),
    Topic('joint_setpoint', 'std_msgs/msg/Float64MultiArray', USER, ('spm_commander',),
          RELIABLE, 'any', 'target strokes a1, a2, a3 [m] (the DPK branch nearest the last '
          'goal)', pub='ros2 topic pub --once -w 1 /joint_setpoint '
          'std_msgs/msg/Float64MultiArray "{data: [0.5164, 0.4306, 0.4456]}"'),
    Topic('reference', 'spm_interfaces/msg/ReferenceSegment', 'spm_commander',
          ('spm_controller', 'spm_visualizer'), REFERENCE, 'one per accepted set point '
          '(coalesced at `publish_rate_hz`, 50 Hz)', 'one trajectory segment, latched: '
          '`seq`, `t0`, `duration`, `space` (task, joint), `profile` (step, quintic, '
          'trapezoid, fourier, stop), `start`, `goal`, `coefficients` (fourier: the excitation\'s '
          '`T, H, a(3 H), b(3 H)`, sent by `case_study --case E`); the controller samples it '
          'at each update'),
    Topic('commander_status', 'spm_interfaces/msg/CommanderStatus', 'spm_commander', ('all',),
          STATUS, 'after every set point', '`seq` (of the last accepted set point), '
          '`refused` (a count), `goal_phi`, `outcome` (`accepted` or `refused`) of the last '
          'set point and its `topic`; accepted: `space`, `goal`, `profile`, `duration`, `t0`; '
          'refused: `reason`'),
    Topic('orientation', 'geometry_msgs/msg/Vector3', 'spm_kinematics', ('spm_commander',
          'all'), RELIABLE, '`orientation_rate_hz` (100 Hz of sim time)', 'phi [rad] by DPK '
          '(tracking) of the first `joint_states` of every 10 ms of sim time', LOCKSTEP),
    Topic('kinematics_status', 'spm_interfaces/msg/KinematicsStatus', 'spm_kinematics',
          ('all',), STATUS, 'per refused request', '`refused` (a count), `topic`, `reason` of '
          'the last refused request'),
    Topic('controller_state', 'spm_interfaces/msg/ControllerState', 'spm_controller',
          ('all',), RELIABLE, '`state_rate_hz` (100 Hz of sim time)', 'the signals of Figs. '
          '11-15 by name, `header.stamp` the sim time of the state answered: `a_d`, `a`, '
          '`joint_error`, `phi_d`, `phi`, `task_error`, `gravity`, `thrust_unsat`, `thrust`, '
          '`integral`, `saturated`, `singularity`, the `wrench` used, `sensor_fault`, '
          '`contact_force`, `force_demand`, `contact_force_setpoint` (the set force in force '
          '[N]: what `plot` takes its presses from), `contact_guard`, `loop_period`, '
          '`compute_time`, `watchdog`, `invalid_messages` ([messages](#messages))', LOCKSTEP),
    Topic('controller_status', 'spm_interfaces/msg/ControllerStatus', 'spm_controller',
          ('all',), STATUS, 'on every change', '`controller`, `id`, `reference_seq` (the '
          "last accepted segment's `seq`: what `case_study` waits for), `goal`, `run_id` (the "
          'plant run followed), `reference_t0` (sim time the segment in force starts [s], '
          'what `plot` takes as its step time), `watchdog`, `silences` (mode lockstep: '
          'silences longer than `watchdog_timeout`), `invalid_messages` (ignored or refused '
          'messages: states, readings, set forces), `contact_guard`, '
          '`contact_force_setpoint`, `max_contact_force`, `sensor_fault` (empty, or why '
          'the `tool_wrench` reading is not used: stale, missing, frozen), `event` (what '
          'happened last, in words)'),
    Topic('robot_markers', 'visualization_msgs/msg/MarkerArray', 'spm_visualizer',
          ('RViz2', 'Foxglove'), RELIABLE, '`rate_hz` (30 Hz)', 'the robot in 3D, frame '
          '`spm_base` (the plane: `spm_environment`); the platform marker (`ns: platform`) '
          'has the platform rotation as its pose orientation ([namespaces](#robot_markers))'),
    Topic('/tf', 'tf2_msgs/msg/TFMessage', 'spm_kinematics', ('RViz2', 'Foxglove', 'all'), TF,
          'with `orientation` (100 Hz of sim time)', 'every moving joint of the URDF: the '
          'platform\'s virtual chain, each leg\'s slider, link 1, link 2; stamped as the '
          '`joint_states` they come from ([frames](frames.md))', LOCKSTEP),
    Topic('/tf_static', 'tf2_msgs/msg/TFMessage', 'spm_kinematics', ('RViz2', 'Foxglove',
          'all'), TF_STATIC, 'once, latched; again when the plane changes', 'the fixed '
          'frames: `spm_tool` (the F/T sensor of `tool_wrench`) on `spm_platform`, '
          '`spm_tool_tip` and `tool0` (REP 199\'s flange) on `spm_tool`; `spm_environment` '
          'on `spm_base`: the plane of `plant_status` (origin `plane_point`, z `plane_normal`; '
          '[frames](frames.md#the-environments-frame)), by a writer of its own'),
    Topic('robot_description', 'std_msgs/msg/String', 'spm_kinematics', ('RViz2', 'Foxglove',
          'all'), TF_STATIC, 'once, latched', 'the URDF (`share/spm_control/urdf/spm.urdf`), '
          "as robot_state_publisher offers it"),
    Topic('recorder_status', 'spm_interfaces/msg/RecorderStatus', 'spm_recorder', ('all',),
          STATUS, '5 Hz of wall time', '`bag` (its directory), `topics`: per topic its '
          '`type`, `count` (messages written so far: what `case_study` waits for before it '
          'stops the recorder) or why it is `refused` (a type it cannot load)',
          recorded=False),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', EVERY_NODE,
          ('rqt_robot_monitor', 'all'), RELIABLE, '1 Hz of wall time and on every change',
          'one DiagnosticStatus '
          'per concern of each node, named `<node>: <concern>`, `hardware_id` the robot\'s '
          'name; levels by the rules of [diagnostics](diagnostics.md)'),
)


#: topics a node opens only in a mode that the default graph does not run (not in the docs'
#: tables, nor in the running graph's test): still rows, so that no endpoint is outside a table
MODE_TOPICS: tuple[Topic, ...] = (
    Topic('tf_joint_states', 'sensor_msgs/msg/JointState', 'spm_kinematics',
          ('robot_state_publisher',), RELIABLE, 'with `orientation`',
          "`tf_publish:=joint_states`: the URDF's moving joints, for a robot_state_publisher "
          'remapped to read it', recorded=False),
)


def recorded_topics() -> list[str]:
    """Return the topics the recorder records unless told otherwise (its ``topics``)."""
    return [t.name for t in TOPICS + MODE_TOPICS if t.recorded]


def topic(name: str) -> Topic:
    """Return the row of topic ``name`` (of TOPICS or MODE_TOPICS); KeyError if none."""
    for t in TOPICS + MODE_TOPICS:
        if t.name == name:
            return t
    raise KeyError(f'{name!r} is not a topic of spm_control/interface.py TOPICS: add a row')


@dataclasses.dataclass(frozen=True)
class Service:
    """One service of the graph (the nodes' standard parameter services aside).

    ``name`` is relative (``reset``) or private to its server (``~/ipk``: ``/spm_kinematics/ipk``);
    ``call``: the ``ros2 service call`` line that works (the docs show it, a test sends it).
    """

    name: str
    type: str
    server: str
    does: str
    call: str = ''

    @property
    def path(self) -> str:
        """Return the absolute name in a graph without a namespace."""
        return '/' + (self.server + self.name[1:] if self.name.startswith('~') else self.name)


SERVICES: tuple[Service, ...] = (
    Service('reset', 'std_srvs/srv/Trigger', 'spm_plant', 'back to `initial_strokes` at rest, '
            'sim time 0, a new run, brakes on until the next command'),
    Service('~/ipk', 'spm_interfaces/srv/Ipk', 'spm_kinematics', 'inverse kinematics: '
            '`phi` [rad] in; `strokes` [m], the passive joints (`prismatic_strokes` [m], '
            '`theta`, `psi` [rad]), `success`, `reason` (the limit, when unreachable) out',
            call='ros2 service call /spm_kinematics/ipk spm_interfaces/srv/Ipk '
            '"{phi: {x: -0.2618, y: -0.2618, z: -0.2618}}"'),
    Service('~/dpk', 'spm_interfaces/srv/Dpk', 'spm_kinematics', 'direct kinematics: '
            '`strokes` [m] (and `hint` [rad] with `use_hint`) in; every real solution '
            '(`solutions`, feasible ones first), `feasible` per solution, `nearest` (the index '
            'of the feasible one nearest the hint, else home), `phi` (that one), `success`, '
            '`reason` out',
            call='ros2 service call /spm_kinematics/dpk spm_interfaces/srv/Dpk '
            '"{strokes: [0.5164, 0.4306, 0.4456], use_hint: true, '
            'hint: {x: -0.26, y: -0.26, z: -0.26}}"'),
)


def service(name: str) -> Service:
    """Return the row of service ``name``; KeyError if none."""
    return _row(SERVICES, name, 'a service of spm_control/interface.py SERVICES')


def _row(rows, name: str, what: str):
    for r in rows:
        if r.name == name:
            return r
    raise KeyError(f'{name!r} is not {what}: add a row')


@dataclasses.dataclass(frozen=True)
class Action(Service):
    """One action server of the graph: ``name`` as :class:`Service`'s, ``send_goal`` its line."""

    send_goal: str = ''


ACTIONS: tuple[Action, ...] = (
    Action('~/move', 'spm_interfaces/action/Move', 'spm_commander', 'a motion to `phi` [rad] '
           '(or `strokes` [m] with `space: joint`) along `profile` over `duration` (empty / 0: '
           'the commander\'s parameters); refused at once outside the workspace (the reason on '
           '`commander_status` and in the log); feedback at `feedback_rate_hz`: `phi`, `error`, '
           '`error_max`, `elapsed`; result: `success`, `reason`, `phi`, `error`, `error_max`, '
           '`settling_time` once the error stays within `tolerance` (`goal_tolerance`) for '
           '`settle_window`; a new goal or set point aborts the running one (with its result), '
           'a cancel holds where the robot is ([motions](#motions-by-action))',
           send_goal='ros2 action send_goal /spm_commander/move spm_interfaces/action/Move '
           '"{phi: {x: -0.2618, y: -0.2618, z: -0.2618}, profile: quintic, duration: 1.0}" '
           '--feedback'),
)


def action(name: str) -> Action:
    """Return the row of action ``name``; KeyError if none."""
    return _row(ACTIONS, name, 'an action of spm_control/interface.py ACTIONS')


#: what every rclpy node has besides the rows above (not listed per node)
STANDARD_TOPICS = ('/rosout', '/parameter_events')
STANDARD_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
                     'get_type_description', 'list_parameters', 'set_parameters',
                     'set_parameters_atomically')


@dataclasses.dataclass(frozen=True)
class Executable:
    """One executable installed to ``<prefix>/lib/spm_control/`` (a setup.py entry point)."""

    name: str
    node: str                          # its node's name, '' for a tool
    role: str


EXECUTABLES: tuple[Executable, ...] = (
    Executable('plant', 'spm_plant', 'the simulated robot (package `spm_sim`)'),
    Executable('kinematics', 'spm_kinematics', 'orientation from `joint_states`; the IPK/DPK '
               'services'),
    Executable('controller', 'spm_controller', 'C1 / C2 / C3 / C4, switchable at run time'),
    Executable('commander', 'spm_commander', 'turns set points and `~/move` goals into '
               'reference segments'),
    Executable('visualizer', 'spm_visualizer', 'the robot in 3D on `robot_markers` (RViz2, '
               'Foxglove)'),
    Executable('record', 'spm_recorder', 'writes a rosbag2 bag (MCAP) of the graph\'s topics, '
               'for machines without `ros2 bag`'),
    Executable('graph', 'several', '`graph [--nodes plant,kinematics,controller,commander]`: '
               'those nodes (any of the six above) composed in one process, one thread; what '
               '`ros2 launch` starts unless `composed:=false`'),
    Executable('case_study', '', 'one experiment end to end: bag, figures, metrics (the nodes '
               'composed in one process; `--processes`: one each)'),
    Executable('plot', '', 'figures and metrics from bags; `plot BAG --animate --out DIR` '
               'writes `DIR/<label>.gif` (and `.mp4` where ffmpeg is installed)'),
    Executable('kinematics_cli', '', 'IPK, DPK and Jacobians on the command line'),
    Executable('study', '', 'the Monte Carlo sensitivity study (`--quick`, `--scheduler '
               'tcp://HOST:PORT`, `--out DIR`): `runs.csv`, `summary.json`, figures'),
    Executable('contact_map', '', 'where C4 (and C3) press stably against a plane: '
               '`contact_map --quick --out DIR [--scheduler tcp://HOST:PORT]` writes '
               '`map.csv` and a figure ([C4](c4.md))'),
    Executable('tune', '', 'robust gain tuning on the study engine: `tune --controller C1 '
               '--quick --out DIR [--seed S] [--scheduler tcp://HOST:PORT]` writes '
               '`tuned.yaml` (a `--params-file`), `trials.csv`, figures ([tuning](tuning.md)); '
               'C1-C3 by default, `--controller C4` on the contact case C'),
    Executable('identify', '', 'the dynamic parameters from bags: `identify BAG [BAG ...] '
               '--out DIR` writes `identified.yaml` (a `robot_file`), `report.md`, figures '
               '([identification](identification.md))'),
    Executable('identify_proof', '', '`make identify`: identification proven on a secret '
               'robot (`--out DIR --seed S`), `proof.md`, `proof.json`'),
)


def node_names() -> list[str]:
    """Return every node that publishes, reads or serves something in the tables."""
    nodes = {t.publisher for t in TOPICS} | {r for t in TOPICS for r in t.readers}
    nodes |= {s.server for s in SERVICES} | {a.server for a in ACTIONS}
    return sorted(n for n in nodes if n.startswith('spm_'))


def user_inputs() -> list[Topic]:
    """Return the topics a user publishes (each with its ``ros2 topic pub`` line)."""
    return [t for t in TOPICS if t.publisher == USER]


def published_by(node: str) -> list[Topic]:
    """Return the topics ``node`` publishes (those of every node included)."""
    return [t for t in TOPICS if t.publisher in (node, EVERY_NODE)]


def read_by(node: str) -> list[Topic]:
    """Return the topics ``node`` subscribes to (a recorder reads what its parameter names)."""
    return [t for t in TOPICS if node in t.readers]


def entry_points(setup_py: Path = ROOT / 'setup.py') -> dict[str, str]:
    """Return name -> 'module:function' of the console scripts that ``setup.py`` declares."""
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'entry_points':
            scripts = ast.literal_eval(node.value)['console_scripts']
            return dict((s.split('=')[0].strip(), s.split('=')[1].strip()) for s in scripts)
    raise ValueError(f'{setup_py} declares no entry_points')
