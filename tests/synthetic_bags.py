"""Synthetic recordings with known answers, written with quad_msgs_util's BagWriter."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from quad_msgs_util.bag.bag_writer import BagWriter, jazzy_typestore, offered_qos

TS = jazzy_typestore()
T = TS.types


def second_order_step(t: np.ndarray, t_step: float, y0: float, y1: float, zeta: float,
                      wn: float) -> np.ndarray:
    """Unit-gain second-order step response from y0 to y1 at t_step (0 < zeta < 1)."""
    tau = np.clip(t - t_step, 0.0, None)
    wd = wn * np.sqrt(1 - zeta ** 2)
    phi = np.arccos(zeta)
    s = 1 - np.exp(-zeta * wn * tau) / np.sqrt(1 - zeta ** 2) * np.sin(wd * tau + phi)
    return y0 + (y1 - y0) * np.where(t >= t_step, s, 0.0)


def first_order_step(t: np.ndarray, t_step: float, y0: float, y1: float,
                     tau: float) -> np.ndarray:
    """First-order step response from y0 to y1 at t_step with time constant tau."""
    d = np.clip(t - t_step, 0.0, None)
    return y0 + (y1 - y0) * np.where(t >= t_step, 1 - np.exp(-d / tau), 0.0)


def _stamp(t: float) -> object:
    ns = int(round(t * 1e9))
    return T['builtin_interfaces/msg/Time'](ns // 1_000_000_000, ns % 1_000_000_000)


def _header(t: float, frame: str = 'base_link') -> object:
    return T['std_msgs/msg/Header'](_stamp(t), frame)


def vector3_stamped(t: float, v: Sequence[float]) -> object:
    """Return a geometry_msgs/Vector3Stamped."""
    return T['geometry_msgs/msg/Vector3Stamped'](
        _header(t), T['geometry_msgs/msg/Vector3'](*(float(x) for x in v)))


def joint_state(t: float, velocity: Sequence[float], effort: Sequence[float],
                names: Sequence[str] = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')) -> object:
    """Return a sensor_msgs/JointState for the four rotors."""
    return T['sensor_msgs/msg/JointState'](
        _header(t), list(names), np.zeros(len(names)), np.asarray(velocity, dtype=float),
        np.asarray(effort, dtype=float))


def wrench(t: float, force: Sequence[float], torque: Sequence[float]) -> object:
    """Return a geometry_msgs/WrenchStamped."""
    v3 = T['geometry_msgs/msg/Vector3']
    return T['geometry_msgs/msg/WrenchStamped'](
        _header(t), T['geometry_msgs/msg/Wrench'](v3(*map(float, force)), v3(*map(float, torque))))


def imu(t: float, w: Sequence[float]) -> object:
    """Return a sensor_msgs/Imu with identity orientation and rates ``w``."""
    v3 = T['geometry_msgs/msg/Vector3']
    return T['sensor_msgs/msg/Imu'](
        _header(t), T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0), np.zeros(9),
        v3(*map(float, w)), np.zeros(9), v3(0.0, 0.0, 9.81), np.zeros(9))


def ser(msg: object) -> bytes:
    """Serialize with the Jazzy typestore."""
    return TS.serialize_cdr(msg, msg.__msgtype__)


def write_run(
    path: Path,
    t: np.ndarray,
    attitude: np.ndarray,
    reference: np.ndarray | None = None,
    *,
    storage: str = 'mcap',
    namespace: str = '/',
    lyapunov: np.ndarray | None = None,
    lyapunov_rate: np.ndarray | None = None,
    effort: tuple[np.ndarray, np.ndarray] | None = None,
    motor_volts: np.ndarray | None = None,
    rotor_speeds: np.ndarray | None = None,
    with_imu: bool = False,
    recv_offset: float = 0.0,
) -> Path:
    """Write a recording with the given arrays (n rows) stamped at ``t`` [s]."""
    ns = '/' + namespace.strip('/') + '/' if namespace.strip('/') else '/'
    w = BagWriter(path, storage)
    q = [offered_qos()]
    conns = {}
    plan = {
        'attitude': ('geometry_msgs/msg/Vector3Stamped', attitude),
        'attitude_reference': ('geometry_msgs/msg/Vector3Stamped', reference),
        'lyapunov': ('geometry_msgs/msg/Vector3Stamped', lyapunov),
        'lyapunov_rate': ('geometry_msgs/msg/Vector3Stamped', lyapunov_rate),
        'control_effort': ('geometry_msgs/msg/WrenchStamped', effort),
        'motor_command': ('sensor_msgs/msg/JointState', motor_volts),
        'rotor_speeds': ('sensor_msgs/msg/JointState', rotor_speeds),
        'imu': ('sensor_msgs/msg/Imu', attitude if with_imu else None),
    }
    for key, (typ, arr) in plan.items():
        if arr is not None:
            conns[key] = w.add_topic(ns + key, typ, q)
    for i, ti in enumerate(t):
        tr = int(round((ti + recv_offset) * 1e9))
        for key, conn in conns.items():
            arr = plan[key][1]
            if key == 'control_effort':
                msg = wrench(ti, (0.0, 0.0, arr[0][i]), arr[1][i])
            elif key == 'motor_command':
                msg = joint_state(ti, np.zeros(4), arr[i])
            elif key == 'rotor_speeds':
                msg = joint_state(ti, arr[i], np.full(4, 6.0))
            elif key == 'imu':
                msg = imu(ti, arr[i])
            else:
                msg = vector3_stamped(ti, arr[i])
            w.write(conn, tr, ser(msg))
    w.close()
    return path
