"""Plots of a run log (the arrays ``pa10drake sim --log`` writes)."""

import numpy as np

from pa10drake.pa10 import JOINT_NAMES, POSITION_LIMITS, VELOCITY_LIMITS


def PathDistance(points, path_points) -> np.ndarray:
    """Each of ``points`` (N × 3)'s distance from the polyline through
    ``path_points`` (M × 3), in their unit."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    path_points = np.asarray(path_points, dtype=float).reshape(-1, 3)
    if len(path_points) == 1:
        return np.linalg.norm(points - path_points[0], axis=1)
    a, b = path_points[:-1], path_points[1:]
    d = b - a
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
    best = np.full(len(points), np.inf)
    for start in range(0, len(points), 2000):  # bounded memory
        q = points[start:start + 2000, None, :]
        s = np.clip(np.sum((q - a) * d, axis=2) / length2, 0.0, 1.0)
        nearest = a + s[..., None] * d
        best[start:start + 2000] = np.linalg.norm(q - nearest,
                                                  axis=2).min(axis=1)
    return best


def PlotLog(log, filename, *, v_m=None, safety_distance=None,
            title="pa10drake run", taught=None, taught_path=False):
    """Draws joint angles, joint speeds against their limits, hand position
    error and hand speed over time into ``filename`` (PNG or SVG).

    ``log`` is a mapping with t, th, vel, frame, target, state and, when
    present, jinv's diagnostics (a panel), the collision guard's
    min_distance (a panel, against ``safety_distance``, mm) and the wrist
    sensor's wrench (a panel: with a force task the measured force in its
    control frame against the reference, else the external force's
    magnitude). With ``taught`` (N × 12 frames, world, mm: the target's
    poses) each pose is marked where the hand came nearest it, and with
    ``taught_path`` the hand's distance from the path through them is
    drawn with its error."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log["t"])
    th = np.asarray(log["th"])
    vel = np.asarray(log["vel"])
    frame = np.asarray(log["frame"])
    target = np.asarray(log["target"])
    state = np.asarray(log["state"])

    diagnostics = log["diagnostics"] if "diagnostics" in log else None
    distance = log["min_distance"] if "min_distance" in log else None
    force = log["wrench"] if "wrench" in log else None
    rows = 4 + (diagnostics is not None) + (distance is not None) + (
        force is not None)
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.75 * rows), sharex=True)
    _plot_joints(axes[0], axes[1], t, th, vel, title)
    _plot_hand(axes[2], axes[3], t, frame, target, v_m)
    if taught is not None and len(taught):
        _mark_taught(axes, t, frame, np.asarray(taught), taught_path)
    arrivals = t[1:][np.diff(state) > 0.5]
    for ta in arrivals:
        for a in axes:
            a.axvline(ta, color="g", lw=0.6, alpha=0.6)
    if diagnostics is not None:
        _plot_jinv(axes[4], t, np.asarray(diagnostics))
    if force is not None:
        _plot_force(axes[-1 - (distance is not None)], t, log)
    if distance is not None:
        _plot_clearance(axes[-1], t, distance, safety_distance)
    axes[-1].set_xlabel("time (s); green lines: arrivals")
    fig.tight_layout()
    fig.savefig(filename, dpi=90)
    plt.close(fig)


def _plot_joints(angles, speeds, t, th, vel, title):
    """The joint angles and commanded speeds, each against its limit."""
    for i, name in enumerate(JOINT_NAMES):
        angles.plot(t, np.rad2deg(th[:, i]) / np.rad2deg(POSITION_LIMITS[i]),
                    label=name)
        speeds.plot(t, vel[:, i] / VELOCITY_LIMITS[i], label=name)
    for ax in (angles, speeds):
        ax.axhline(1, color="k", ls="--", lw=0.8)
        ax.axhline(-1, color="k", ls="--", lw=0.8)
    angles.set_ylabel("angle / software limit")
    angles.set_title(title)
    angles.legend(ncol=7, fontsize=8, loc="lower left")
    speeds.set_ylabel("commanded speed / limit")


def _plot_hand(error, speed, t, frame, target, v_m):
    """The hand's position error and its speed (against v_m)."""
    position_error = np.linalg.norm(target[:, 9:] - frame[:, 9:], axis=1)
    hand_speed = np.zeros_like(t)
    if t.size > 1:
        hand_speed[1:] = np.linalg.norm(np.diff(frame[:, 9:], axis=0),
                                        axis=1) / np.diff(t)
    error.semilogy(t, np.maximum(position_error, 1e-3),
                   label="|p_target − p|")
    error.set_ylabel("hand position error (mm)")
    error.legend(loc="upper right")
    speed.plot(t, hand_speed, label="hand speed")
    if v_m is not None:
        speed.axhline(v_m, color="r", ls="--", lw=0.8, label="v_m")
    speed.set_ylabel("hand speed (mm/s)")
    speed.legend(loc="upper right")


def _mark_taught(axes, t, frame, taught, path):
    """The target's poses marked (orange, numbered) where the hand came
    nearest each; along a path its ends only, and the hand's distance from
    the path."""
    hand = frame[:, 9:]
    marked = taught[[0, -1]] if path and len(taught) > 1 else taught
    numbers = [1, len(taught)] if path and len(taught) > 1 else \
        range(1, len(taught) + 1)
    for number, pose in zip(numbers, marked):
        k = int(np.argmin(np.linalg.norm(hand - pose[9:], axis=1)))
        for ax in axes[2:4]:
            ax.axvline(t[k], color="tab:orange", ls=":", lw=1.0)
        axes[3].annotate(f"pose {number}", (t[k], 0.98),
                         xycoords=("data", "axes fraction"), fontsize=7,
                         color="tab:orange", ha="left", va="top")
    if path:
        distance = PathDistance(hand, taught[:, 9:])
        axes[2].semilogy(t, np.maximum(distance, 1e-3), color="tab:orange",
                         label="from the taught path")
        axes[2].legend(loc="upper right")


def _plot_jinv(ax, t, diagnostics):
    """jinv's condition number, smallest singular value and velocity
    scale."""
    from pa10drake.rmrc.jacobian_inverse import DIAGNOSTICS_NAMES
    column = {name: i for i, name in enumerate(DIAGNOSTICS_NAMES)}
    ax.semilogy(t, diagnostics[:, column["condition"]],
                label="condition number")
    ax.semilogy(t, np.maximum(diagnostics[:, column["sigma_6"]], 1e-3),
                label="σ₆ (mm/rad)")
    ax.set_ylabel("jinv")
    scale = ax.twinx()
    scale.plot(t, diagnostics[:, column["velocity_scale"]], "k--",
               lw=0.8, label="velocity scale")
    scale.set_ylim(0, 1.05)
    scale.set_ylabel("velocity scale")
    ax.legend(loc="upper left")


def _plot_clearance(ax, t, distance, safety_distance):
    """The smallest distance of the guard's pairs, against the safety
    distance."""
    ax.plot(t, distance, label="smallest distance of the checked pairs")
    if safety_distance is not None:
        ax.axhline(safety_distance, color="r", ls="--", lw=0.8,
                   label="safety distance")
    ax.set_ylabel("clearance (mm)")
    ax.legend(loc="upper right")


def _plot_force(ax, t, log):
    """Force against reference on the axes the reference or the reading
    uses, in the force task's control frame; without a task the external
    force's magnitude (sensor)."""
    status = np.asarray(log["force_status"])
    if "force" in log:
        force, reference = np.asarray(log["force"]), np.asarray(
            log["wrench_ref"])
        used = [i for i in range(3) if np.abs(reference[:, i]).max() > 0
                or np.abs(force[:, i]).max() > 1.0] or [0, 1, 2]
        for i in used:
            line, = ax.plot(t, force[:, i], label=f"f{'xyz'[i]} measured")
            ax.plot(t, reference[:, i], ls="--", color=line.get_color(),
                    label=f"f{'xyz'[i]} reference")
        ax.set_ylabel("force, control frame (N)")
    else:
        ax.plot(t, np.linalg.norm(np.asarray(log["wrench"])[:, :3], axis=1),
                label="|external force|")
        ax.set_ylabel("force (N)")
    held = status != 0
    if np.any(held):
        ax.fill_between(t, 0, 1, where=held, color="0.85",
                        transform=ax.get_xaxis_transform(),
                        label="force loop holding (stale, not finite, tare)")
    stopped = np.asarray(log["stopped"]) > 0
    if np.any(stopped):
        ax.axvline(t[np.argmax(stopped)], color="r", lw=1.0,
                   label="protective stop")
    ax.legend(loc="upper right", fontsize=8)
