"""The layout sampler (scenarios.layout.sampler): deterministic, seats on the edges, spots on the table and in reach."""

import itertools
import json
from collections import Counter

import numpy as np
import pytest

from scenarios.layout.feasibility import HUMAN_REACH, REACH_TARGET
from scenarios.layout.sampler import (
    DEFAULT_DISTRIBUTION,
    EDGES,
    LayoutDistribution,
    LayoutSamplerError,
    describe_setup,
    draw_setup,
    draw_setups,
    seat_edge,
)
from scenarios.layout.setups import TABLE_SIZE, Setup, load_setups, placements
from tpinfer import ParameterError

HX, HY = 0.5 * TABLE_SIZE[0], 0.5 * TABLE_SIZE[1]
D = DEFAULT_DISTRIBUTION


@pytest.fixture(scope="module")
def drawn():
    return draw_setups(200, np.random.default_rng(2024))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_one_seed_gives_the_same_layouts_bit_for_bit(tmp_path):
    a = draw_setups(30, np.random.default_rng(5))
    b = draw_setups(30, np.random.default_rng(5))
    assert a == b
    assert json.dumps([s.to_dict() for s in a]) == json.dumps([s.to_dict() for s in b])
    assert draw_setups(30, np.random.default_rng(6)) != a
    path = tmp_path / "drawn.json"
    path.write_text(json.dumps([s.to_dict() for s in a]))
    assert load_setups(str(path)) == a  # the file holds exactly the layouts drawn (rounded when drawn)


def test_every_edge_pairing_but_the_crowded_and_the_far_ones_appears(drawn):
    pairs = Counter((seat_edge(s.human_xy).name, seat_edge(s.robot_xy).name) for s in drawn)
    names = [e.name for e in EDGES]
    excluded = {("x-", "x-"), ("x+", "x+"), ("x-", "x+"), ("x+", "x-")}  # one short end; opposite short ends
    allowed = set(itertools.product(names, names)) - excluded
    assert set(pairs) == allowed, pairs
    assert min(pairs.values()) >= 3
    kinds = Counter((seat_edge(s.human_xy).kind, seat_edge(s.robot_xy).kind,
                     seat_edge(s.human_xy) == seat_edge(s.robot_xy)) for s in drawn)
    assert kinds[("long", "long", True)] > 0 and kinds[("long", "long", False)] > 0  # same side, facing
    assert kinds[("short", "long", False)] > 0 and kinds[("long", "short", False)] > 0


def test_seats_lie_on_the_edges_facing_the_table(drawn):
    for s in drawn:
        for xy, yaw, margin, spread in ((s.human_xy, s.human_yaw, D.human_corner_margin, D.human_yaw_spread),
                                        (s.robot_xy, s.robot_yaw, D.robot_corner_margin, D.robot_yaw_spread)):
            edge = seat_edge(xy)
            x, y = xy
            if edge.kind == "long":
                assert abs(abs(y) - HY) < 1e-9 and abs(x) <= HX - margin + 1e-4
            else:
                assert abs(abs(x) - HX) < 1e-9 and abs(y) <= HY - margin + 1e-4
            assert abs(_wrap(yaw - edge.inward)) <= spread + 1e-4
            inward = np.array([np.cos(yaw), np.sin(yaw)])
            assert np.all(np.abs(np.asarray(xy) + 0.1 * inward) < [HX, HY])  # facing into the table
        gap = np.hypot(*np.subtract(s.human_xy, s.robot_xy))
        assert D.seat_distance[0] - 1e-9 <= gap <= D.seat_distance[1] + 1e-9


def test_spots_and_placements_lie_on_the_table_within_reach(drawn):
    rng = np.random.default_rng(0)
    for s in drawn:
        hf, rf = s.human_frame, s.robot_frame
        cup = rf.apply([*s.robot_cup, 0.0])[:2]
        spots = [hf.apply([*c, 0.0])[:2] for c in s.human_cups]
        cells = np.array([p.b[:2] for p in placements(s, rng)])
        for xy in [cup, *spots, *cells]:
            assert abs(xy[0]) <= HX - D.table_margin + 0.015 and abs(xy[1]) <= HY - D.table_margin + 0.015
        d_cup = np.hypot(*(cup - np.asarray(s.robot_xy)))
        assert D.robot_cup_distance[0] - 1e-3 <= d_cup <= D.robot_cup_distance[1] + 1e-3
        to_base = np.hypot(*(cells - np.asarray(s.robot_xy)).T)
        assert REACH_TARGET[0] <= to_base.min() and to_base.max() <= REACH_TARGET[1]
        assert np.hypot(*(cells - np.asarray(s.human_xy)).T).max() <= HUMAN_REACH
        assert s.human_cups[0][1] < 0 < s.human_cups[1][1]  # the first cup at the human's right
        for a, b in itertools.combinations([cup, *spots], 2):
            assert np.hypot(*(a - b)) >= D.clearance - 1e-3
        assert "human" in describe_setup(s) and "cup spot" in describe_setup(s)


def test_bad_parameters_and_a_bad_rng_are_typed_errors():
    with pytest.raises(LayoutSamplerError, match="seat_distance"):
        LayoutDistribution(seat_distance=(0.9, 0.4))
    with pytest.raises(LayoutSamplerError, match="human_corner_margin"):
        LayoutDistribution(human_corner_margin=0.4)
    with pytest.raises(ParameterError, match="numpy.random.Generator"):
        draw_setup(np.random.RandomState(0))
    with pytest.raises(LayoutSamplerError, match="no layout satisfies"):  # seats 2 m apart fit no table
        draw_setup(np.random.default_rng(0), LayoutDistribution(seat_distance=(2.0, 3.0), max_tries=50))


def test_a_drawn_layout_is_a_plain_setup():
    s = draw_setup(np.random.default_rng(1), name="mine")
    assert isinstance(s, Setup) and s.name == "mine"
    assert Setup.from_dict(s.to_dict()) == s
