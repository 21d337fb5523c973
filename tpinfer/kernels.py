"""The optional compiled kernels of the hot loops (``tpinfer/em_kernel.c``, built by ``setup.py``), and the switch.

A prediction of the recommended method is a few dozen small array computations on 200 steps; at
these sizes numpy spends most of its time on per-call overhead (1-5 µs a call, some hundred calls).
Four of them are compiled, each the same arithmetic as the Python function that stays the reference
(tests/test_kernels.py checks every one against it to rounding, about 1e-12 relative):

* ``world`` and ``product``: the frames' world precisions and informations summed
  (eq 3.3-3.4) and their product of Gaussians (eq 3.5-3.6): :func:`tpinfer.retrieval.fuse`,
  :func:`tpinfer.retrieval.product_gaussian`, :func:`tpinfer.reconcile.retrieve_per_step` and
  ``tpinfer.tp_partial``'s world terms;
* ``yaw_search`` and ``yaw_costs``: the planar likelihood's global yaw search and its cost curve
  (:mod:`tpinfer.tp_partial`); ``local_step``: its re-linearised step of the in-plane design
  (D = 2, or a planar axis with scaling or a mirror);
* ``procrustes``: weighted Procrustes of a rotation in a plane (about an axis, or 2-D; no mirror),
  :func:`tpinfer.procrustes.procrustes_normalized`;
* ``reconcile``: a pair of frames reconciled step by step (:func:`tpinfer.reconcile.reconciled_frames`);
* ``departures``: how far pairs of frames depart from training (:func:`tpinfer.frame_relations.departures`);
* ``dtw_last_row``: the open-end DTW costs of the phase estimate, with velocities
  (:func:`tpinfer.phase.dtw_prefix_costs`, ``dtaidistance``'s numbers bit for bit), and ``align``: the
  DTW alignment's means (:func:`tpinfer.tp_em.dtw_align`);
* ``planar`` and ``em_prepare``: the EM loop of :func:`tpinfer.tp_em.em_match` and its inputs (its own
  switch, ``tpinfer.tp_em.em_kernel``).

Where the Python function raises (degenerate input) or takes a rare branch (a singular normal matrix, a
half turn), the kernel says so and the Python code runs. Loops that vectorise are also compiled for
AVX2 where the CPU has it (no FMA: the same numbers). Measured (``tpinfer-sim bench``, ``recommended_*``
keys, against the code before, interleaved in one process): the recommended preset fits 4-6 times and
predicts 3-9 times faster.

Without a C compiler the install goes on and the Python code runs, more slowly. :data:`compiled`
is the extension module or None; setting it to None (``monkeypatch.setattr(tpinfer.kernels,
"compiled", None)``) runs the Python reference everywhere but the EM loop.
"""

from __future__ import annotations

try:  # built by setup.py (optional=True); without a C compiler the Python code runs
    from tpinfer import em_kernel as compiled
except ImportError:  # pragma: no cover - depends on the install
    compiled = None


def available() -> bool:
    """Whether the compiled kernels are used (built and not switched off)."""
    return compiled is not None


__all__ = ["available", "compiled"]
