"""The guard's lines in a run's summary (`pa10drake sim|hw` with --log or
--plot), from the log's arrays."""

import numpy as np

from pa10drake.guard.collision_guard import (
    HOLDS, MODE_WORDS, PASSES, RECOVERY_DEPTH_MM)


def PrintGuardSummary(arrays, scenario):
    """The clearance, and each time the guard pushed the arm out of the
    safety distance, held a pair under it that no joint can push out, or
    stopped the arm: in how many steps, when, which pairs (by name, the
    closest each came), why."""
    active = arrays["active_constraints"]
    safety = scenario.collision.safety_distance_mm
    print(f"clearance: smallest {arrays['min_distance'].min():.1f} "
          f"mm (safety {safety:g} mm); guard constraints active in "
          f"{np.count_nonzero(active > 0)} of {active.size} steps "
          f"(at most {int(active.max())} at once), arm stopped by "
          f"the guard in {np.count_nonzero(active < 0)}")
    state, t, names = arrays["guard_state"], arrays["t"], arrays["guard_pairs"]
    modes = state[:, 0].astype(int)
    distances = np.where(state[:, 1::2] >= 0, state[:, 2::2], np.inf)
    held_inside = (modes == HOLDS) & (
        distances.min(axis=1) < safety - RECOVERY_DEPTH_MM)
    episodes = [(modes == mode, MODE_WORDS[mode])
                for mode in sorted(set(modes.tolist()) - {PASSES, HOLDS},
                                   reverse=True)]
    episodes.append((held_inside, "holds pairs under the safety distance "
                                  "that no joint can push out"))
    for steps, words in episodes:
        steps = np.flatnonzero(steps)
        if not steps.size:
            continue
        closest = {}
        for row in state[steps]:
            for pair, distance in zip(row[1::2], row[2::2]):
                if pair >= 0:
                    name = str(names[int(pair)])
                    closest[name] = min(distance, closest.get(name, np.inf))
        which = ", ".join(f"{name} (closest {distance:.1f} mm)"
                          for name, distance in sorted(
                              closest.items(), key=lambda item: item[1]))
        print(f"guard, in {steps.size} steps between t = {t[steps[0]]:.3f} "
              f"and {t[steps[-1]]:.3f} s: {words}"
              + (f": {which}" if which else ""))
