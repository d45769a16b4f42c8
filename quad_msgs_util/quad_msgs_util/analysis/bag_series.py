"""
Read the project's topics (docs/ARCHITECTURE.md) from rosbag2 bags into numpy time series.

Works on bags of this package's recorder and of ``ros2 bag record`` (MCAP or sqlite3, a bag
directory or a bare ``.mcap``/``.db3`` file, several files of one recording). Message
definitions come from the bag, with the Jazzy typestore as fallback. Time is ``header.stamp``
where the message has one (unless every stamp is zero), else the bag receive time; all in
seconds. Missing topics are tolerated (listed in ``BagSeries.missing``); an unreadable bag
raises :class:`BagReadError` with a one-line message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import sqlite3
import struct
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from quad_msgs_util.analysis.cdr_columns import decode_columns, paths_like
from quad_msgs_util.interface import AXIS_NAMES as AXES, MESSAGE_TYPES, ROTOR_NAMES as ROTORS
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore, Stores


class BagReadError(Exception):
    """A bag is missing, truncated or unreadable; the message is one line for the user."""


@dataclass
class Series:
    """Samples of one topic, sorted by ``t``; ``data`` values have one row per sample."""

    topic: str
    msgtype: str
    t: np.ndarray
    t_recv: np.ndarray
    data: dict[str, np.ndarray]
    time_source: str = 'header'

    def __getitem__(self, name: str) -> np.ndarray:
        """Return the data column ``name``."""
        return self.data[name]

    def __len__(self) -> int:
        """Return the number of samples."""
        return len(self.t)


@dataclass
class DiagnosticSample:
    """One DiagnosticArray: time and its statuses."""

    t: float
    statuses: list[dict[str, Any]]


@dataclass
class BagSeries:
    """All known topics of one recording."""

    paths: list[Path]
    namespace: str
    series: dict[str, Series]
    missing: list[str]
    diagnostics: list[DiagnosticSample] = field(default_factory=list)
    other_topics: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    message_count: int = 0

    @property
    def label(self) -> str:
        """Return a short name for the recording (the bag directory name)."""
        p = self.paths[0]
        return p.stem if p.is_file() else p.name

    @property
    def t0(self) -> float:
        """Return the start time: the earliest sample of attitude, imu or reference."""
        for key in ('attitude', 'imu', 'attitude_reference', 'odom'):
            if key in self.series and len(self.series[key]):
                return float(self.series[key].t[0])
        starts = [float(s.t[0]) for s in self.series.values() if len(s)]
        return min(starts) if starts else 0.0

    def get(self, key: str) -> Series | None:
        """Return the series of topic key ``key`` (e.g. ``attitude``) or None."""
        return self.series.get(key)

    def __contains__(self, key: object) -> bool:
        """Tell whether topic key ``key`` has data."""
        return key in self.series


# -- extractors: decoded columns -> data dict ---------------------------------------------------
Cols = dict[str, np.ndarray]


def _stack(cols: Cols, n: int, paths: Sequence[str]) -> np.ndarray:
    out = np.full((n, len(paths)), np.nan)
    for j, p in enumerate(paths):
        if p in cols:
            out[:, j] = cols[p]
    return out


def _xyz(prefix: str) -> list[str]:
    return [f'{prefix}.x', f'{prefix}.y', f'{prefix}.z']


def _vector3(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {'value': _stack(cols, n, _xyz('vector'))}


def _imu(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {
        'orientation': _stack(cols, n, [f'orientation.{c}' for c in 'xyzw']),
        'angular_velocity': _stack(cols, n, _xyz('angular_velocity')),
        'linear_acceleration': _stack(cols, n, _xyz('linear_acceleration')),
    }


def _quaternion(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {'value': _stack(cols, n, [f'quaternion.{c}' for c in 'xyzw'])}


def _wrench(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {'force': _stack(cols, n, _xyz('wrench.force')),
            'torque': _stack(cols, n, _xyz('wrench.torque'))}


def _odom(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {
        'position': _stack(cols, n, _xyz('pose.pose.position')),
        'orientation': _stack(cols, n, [f'pose.pose.orientation.{c}' for c in 'xyzw']),
        'linear_velocity': _stack(cols, n, _xyz('twist.twist.linear')),
        'angular_velocity': _stack(cols, n, _xyz('twist.twist.angular')),
    }


def _battery(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {name: _stack(cols, n, [name])[:, 0] for name in ('voltage', 'current', 'percentage')}


def _clock(cols: Cols, n: int) -> dict[str, np.ndarray]:
    return {'clock': cols['clock.sec'] + 1e-9 * cols['clock.nanosec']}


def joint_state_data(cols: Cols, n: int) -> dict[str, np.ndarray]:
    """Velocity/effort/position per rotor_1..4, by joint name (NaN where absent)."""
    names = [cols[p] for p in paths_like(cols, 'name')]
    out = {}
    for fld in ('position', 'velocity', 'effort'):
        src = paths_like(cols, fld)
        arr = np.full((n, len(ROTORS)), np.nan)
        for j, rotor in enumerate(ROTORS):
            for k, col in enumerate(names):
                if k >= len(src):
                    break
                hit = col == rotor
                if hit.any():
                    arr[hit, j] = cols[src[k]][hit]
        if not names:  # unnamed joints: take them in order
            for k, p in enumerate(src[:len(ROTORS)]):
                arr[:, k] = cols[p]
        out[fld] = arr
    return out


Extractor = Callable[[Cols, int], dict[str, np.ndarray]]
JOINT_PATHS = ['header.stamp', 'name', 'position', 'velocity', 'effort']

# topic key -> (decoded path prefixes, extractor); the message types are the interface table's
_READ: dict[str, tuple[list[str], Extractor]] = {
    'imu': (['header.stamp', 'orientation', 'angular_velocity', 'linear_acceleration'], _imu),
    'attitude': (['header.stamp', 'vector'], _vector3),
    'rotor_speeds': (JOINT_PATHS, joint_state_data),
    'odom': (['header.stamp', 'pose.pose', 'twist.twist'], _odom),
    'battery': (['header.stamp', 'voltage', 'current', 'percentage'], _battery),
    '/clock': (['clock'], _clock),
    'motor_command': (JOINT_PATHS, joint_state_data),
    'attitude_setpoint': (['header.stamp', 'vector'], _vector3),
    'attitude_setpoint_quaternion': (['header.stamp', 'quaternion'], _quaternion),
    'thrust_setpoint': (['header.stamp', 'wrench'], _wrench),
    'rate_setpoint': (['header.stamp', 'vector'], _vector3),
    'attitude_reference': (['header.stamp', 'vector'], _vector3),
    'control_effort': (['header.stamp', 'wrench'], _wrench),
    'lyapunov': (['header.stamp', 'vector'], _vector3),
    'lyapunov_rate': (['header.stamp', 'vector'], _vector3),
}
# topic key -> (message type, decoded path prefixes, extractor)
TOPICS: dict[str, tuple[str, list[str], Extractor]] = {
    key: (MESSAGE_TYPES[key], paths, extractor) for key, (paths, extractor) in _READ.items()}
# topics read whole (not as columns): the trajectory's points, the diagnostics' statuses
SPECIAL = {key: MESSAGE_TYPES[key] for key in ('attitude_trajectory', '/diagnostics')}
ALL_KEYS = [*TOPICS, *SPECIAL]


def _typestore() -> Any:
    return get_typestore(Stores.ROS2_JAZZY)


def match_topics(
    names: Iterable[str],
    keys: Sequence[str] = ALL_KEYS,
    namespace: str | None = None,
) -> tuple[str, dict[str, str]]:
    """
    Map topic keys to bag topic names; return ``(namespace, {key: topic})``.

    Relative keys live in ``namespace`` (``/`` or ``/quad1/``); absolute keys (``/clock``)
    match exactly. With ``namespace=None`` the namespace holding most keys is taken, and a tie
    between namespaces raises BagReadError.
    """
    names = list(names)
    rel = [k for k in keys if not k.startswith('/')]
    if namespace is None:
        votes: dict[str, int] = {}
        for name in names:
            for key in rel:
                if name == f'/{key}' or name.endswith(f'/{key}'):
                    ns = name[:len(name) - len(key)]
                    votes[ns] = votes.get(ns, 0) + 1
        if votes:
            best = max(votes.values())
            tops = sorted(ns for ns, v in votes.items() if v == best)
            if len(tops) > 1:
                raise BagReadError(
                    f'topics of several namespaces {tops} in the bag; choose one with namespace')
            namespace = tops[0]
        else:
            namespace = '/'
    ns = '/' + namespace.strip('/') + '/' if namespace.strip('/') else '/'
    found = {}
    for key in keys:
        want = key if key.startswith('/') else ns + key
        if want in names:
            found[key] = want
    return ns, found


def _times(cols: Cols, t_recv: np.ndarray) -> tuple[np.ndarray, str]:
    if 'header.stamp.sec' in cols:
        t = cols['header.stamp.sec'] + 1e-9 * cols['header.stamp.nanosec']
        if np.any(t != 0):
            return np.asarray(t, dtype=np.float64), 'header'
    if 'clock.sec' in cols:
        return cols['clock.sec'] + 1e-9 * cols['clock.nanosec'], 'clock'
    return t_recv, 'receive'


def _make_series(key: str, topic: str, raws: list[bytes], t_recv: np.ndarray,
                 typestore: Any) -> Series:
    msgtype, wanted, extract = TOPICS[key]
    cols, _ = decode_columns(raws, msgtype, typestore, wanted)
    n = len(raws)
    t, source = _times(cols, t_recv)
    data = extract(cols, n)
    order = np.argsort(t, kind='stable')
    if np.any(order != np.arange(n)):
        t, t_recv = t[order], t_recv[order]
        data = {k: v[order] for k, v in data.items()}
    return Series(topic, msgtype, t, t_recv, data, source)


def _trajectory(topic: str, raws: list[bytes], t_recv: np.ndarray, typestore: Any) -> Series:
    """Expand JointTrajectory points into samples at stamp + time_from_start per axis."""
    ts: list[float] = []
    rows: list[list[float]] = []
    rates: list[list[float]] = []
    for raw, tr in zip(raws, t_recv):
        msg = typestore.deserialize_cdr(raw, SPECIAL['attitude_trajectory'])
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        base = stamp if stamp != 0 else float(tr)
        idx = [list(msg.joint_names).index(a) if a in msg.joint_names else -1 for a in AXES]
        for pt in msg.points:
            ts.append(base + pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec)
            pos = list(pt.positions)
            vel = list(pt.velocities)
            rows.append([pos[i] if 0 <= i < len(pos) else np.nan for i in idx])
            rates.append([vel[i] if 0 <= i < len(vel) else np.nan for i in idx])
    t = np.asarray(ts, dtype=np.float64)
    order = np.argsort(t, kind='stable')
    value = np.asarray(rows, dtype=np.float64).reshape(-1, 3)[order]
    rate = np.asarray(rates, dtype=np.float64).reshape(-1, 3)[order]
    return Series(topic, SPECIAL['attitude_trajectory'], t[order],
                  np.full(len(t), np.nan), {'value': value, 'rate': rate}, 'header')


def _diagnostics(raws: list[bytes], t_recv: np.ndarray, typestore: Any) -> list[DiagnosticSample]:
    out = []
    for raw, tr in zip(raws, t_recv):
        msg = typestore.deserialize_cdr(raw, SPECIAL['/diagnostics'])
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        statuses = [{
            'name': st.name, 'level': int(st.level), 'message': st.message,
            'hardware_id': st.hardware_id,
            'values': {kv.key: kv.value for kv in st.values},
        } for st in msg.status]
        out.append(DiagnosticSample(stamp if stamp != 0 else float(tr), statuses))
    out.sort(key=lambda d: d.t)
    return out


def _check_paths(paths: Sequence[Path]) -> None:
    for p in paths:
        if not p.exists():
            raise BagReadError(f'bag {p} does not exist')
        if p.is_dir() and not (p / 'metadata.yaml').exists():
            if any(p.glob('*.mcap')) or any(p.glob('*.db3')):
                raise BagReadError(
                    f'bag {p} has no metadata.yaml (was the recorder killed?); '
                    f'run `record --recover {p}` first')
            raise BagReadError(f'{p} is not a rosbag2 bag (no metadata.yaml)')


def read_bag_series(
    paths: Path | str | Sequence[Path | str],
    *,
    namespace: str | None = None,
    keys: Sequence[str] = ALL_KEYS,
) -> BagSeries:
    """Read the topics ``keys`` of one recording (one or several bags) into time series."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    plist = [Path(p) for p in paths]
    if not plist:
        raise BagReadError('no bag given')
    _check_paths(plist)
    label = ', '.join(str(p) for p in plist)
    jazzy = _typestore()
    try:
        with AnyReader(plist, default_typestore=jazzy) as reader:
            by_topic: dict[str, list[Any]] = {}
            for conn in reader.connections:
                by_topic.setdefault(conn.topic, []).append(conn)
            ns, found = match_topics(by_topic, keys, namespace)
            warnings: list[str] = []
            selected = []
            for key, topic in list(found.items()):
                want = TOPICS[key][0] if key in TOPICS else SPECIAL[key]
                conns = [c for c in by_topic[topic] if c.msgtype == want]
                if not conns:
                    warnings.append(f'{topic} has type {by_topic[topic][0].msgtype}, '
                                    f'expected {want}: ignored')
                    del found[key]
                    continue
                selected.extend(conns)
            raws: dict[str, list[bytes]] = {t: [] for t in found.values()}
            recv: dict[str, list[int]] = {t: [] for t in found.values()}
            count = 0
            for conn, t_ns, raw in (reader.messages(connections=selected) if selected else ()):
                raws[conn.topic].append(raw)
                recv[conn.topic].append(t_ns)
                count += 1
            typestore = reader.typestore
            series: dict[str, Series] = {}
            diagnostics: list[DiagnosticSample] = []
            for key, topic in found.items():
                if not raws[topic]:
                    continue
                t_recv = np.asarray(recv[topic], dtype=np.float64) * 1e-9
                if key == '/diagnostics':
                    diagnostics = _diagnostics(raws[topic], t_recv, typestore)
                elif key == 'attitude_trajectory':
                    series[key] = _trajectory(topic, raws[topic], t_recv, typestore)
                else:
                    series[key] = _make_series(key, topic, raws[topic], t_recv, typestore)
            others = sorted(set(by_topic) - set(found.values()))
    except BagReadError:
        raise
    except (AnyReaderError, ReaderError, SerdeError) as err:
        raise BagReadError(f'cannot read bag {label}: {_one_line(err)}') from None
    except (OSError, sqlite3.Error, struct.error, EOFError, ValueError, KeyError) as err:
        raise BagReadError(
            f'bag {label} is truncated or corrupt ({type(err).__name__}: {_one_line(err)})'
        ) from None
    missing = [k for k in keys if k not in series and not (k == '/diagnostics' and diagnostics)]
    return BagSeries(plist, ns, series, missing, diagnostics, others, warnings, count)


def _one_line(err: BaseException) -> str:
    text = ' '.join(str(a) for a in err.args) if err.args else type(err).__name__
    return ' '.join(text.split())
