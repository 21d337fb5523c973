"""tpinfer on its own: TP-inference on 2-D demonstrations, no simulator.

The human reaches a spot somewhere on a table and draws a short stroke there (the spot and
the stroke's direction are the task parameter, an object frame), the robot answers by reaching
the spot from its side. From eight demonstrations, TP-inference (thesis ch. 3) infers the
object's frame from a new human movement and retrieves the robot's; the robot's end point is
compared with the demonstration's::

    python examples/tpinfer_alone.py

Everything in ``tpinfer`` works in 2-D and 3-D; frames map local to world, ``x = A x_local + b``.
"""

from __future__ import annotations

import numpy as np

from tpinfer import Demonstration, Frame, TPInference


def demonstration(rng: np.random.Generator, steps: int = 200) -> Demonstration:
    """One 2-D demonstration: the human at (0, -0.4) strokes at an object frame, the robot at (0, 0.4) reaches it,
    in [m]."""
    human_seat, robot_seat = Frame(np.eye(2), [0.0, -0.4]), Frame(-np.eye(2), [0.0, 0.4])
    yaw = rng.uniform(-0.4, 0.4)
    obj = Frame(np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]), rng.uniform(-0.2, 0.2, 2))
    s = np.linspace(0.0, 1.0, steps)[:, None]
    ease = s * s * (3 - 2 * s)  # smooth start and stop
    reach = np.clip(s / 0.7, 0.0, 1.0)
    stroke = np.clip((s - 0.7) / 0.3, 0.0, 1.0)
    # the human reaches the stroke's start, then strokes 6 cm along the object's x axis
    start, end = obj.apply([-0.03, 0.0]), obj.apply([0.03, 0.0])
    human = human_seat.b + reach * reach * (3 - 2 * reach) * (start - human_seat.b) + stroke * (end - start)
    robot = robot_seat.b + ease * (obj.apply([0.0, 0.02]) - robot_seat.b)
    human = human + rng.normal(0.0, 0.0005, human.shape)
    return Demonstration(human, robot, {"human": human_seat, "robot": robot_seat, "object": obj})


def main() -> float:
    """Fit on 8 demonstrations, predict a 9th; print and return the robot's end-point error in [m]."""
    rng = np.random.default_rng(0)
    demos = [demonstration(rng) for _ in range(9)]
    train, test = demos[:8], demos[8]
    model = TPInference(reg="auto").fit(train)  # lambda (eq 3.1) chosen in fit by leave-one-out
    known = {"human": test.frames["human"], "robot": test.frames["robot"]}
    pred = model.predict(test.human, known_frames=known)
    error = float(np.linalg.norm(pred.robot[-1] - test.robot[-1]))
    inferred = pred.frames["object"].b
    print(f"{model!r}: object inferred at ({inferred[0]:.3f}, {inferred[1]:.3f}) m, true "
          f"({test.frames['object'].b[0]:.3f}, {test.frames['object'].b[1]:.3f}) m; robot end-point error "
          f"{1000 * error:.1f} mm")
    return error


if __name__ == "__main__":
    main()
