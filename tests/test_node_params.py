"""Node parameters: declared from the specs, refused at start-up and through set_parameters."""

from __future__ import annotations

import math

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402

from tsm_controller.controller_node import ControllerNode  # noqa: E402
from tsm_controller.config import ControllerConfig  # noqa: E402
from tsm_estimator.config import EstimatorConfig  # noqa: E402
from tsm_estimator.estimator_node import EstimatorNode  # noqa: E402
from tsm_msgs_py.params import iter_specs  # noqa: E402
from tsm_plant.plant import PlantParams  # noqa: E402
from tsm_plant.plant_node import PlantNode  # noqa: E402
from tsm_tools.launch import Domain  # noqa: E402

NODES = {'controller': (ControllerNode, ControllerConfig), 'estimator': (EstimatorNode, EstimatorConfig),
         'plant': (PlantNode, PlantParams)}


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    import os
    os.environ.setdefault('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros-log')))
    domain = Domain()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain.id)
    yield ctx
    rclpy.shutdown(context=ctx)
    domain.release()


def make(ros, kind):
    cls = NODES[kind][0]
    import rclpy.node
    orig = rclpy.node.Node.__init__

    def init(self, name, **kw):
        orig(self, name, context=ros, **kw)

    rclpy.node.Node.__init__ = init
    try:
        return cls()
    finally:
        rclpy.node.Node.__init__ = orig


def wrong_values(f):
    d = f.default
    if isinstance(d, bool):
        return [1.5]
    if isinstance(d, str):
        return [2.0]
    rng = f.metadata['range']
    out = ['text', math.nan] if isinstance(d, float) else ['text', 0.5]
    if rng.low is not None:
        out.append(rng.low - 1.0 if not rng.low_open else rng.low)
    if rng.high is not None:
        out.append(rng.high + 1.0 if not rng.high_open else rng.high)
    return out


CASES = [(kind, name, f) for kind, (_, cls) in NODES.items() for name, f in iter_specs(cls)]


@pytest.mark.parametrize('kind,name,f', CASES, ids=[f'{k}:{n}' for k, n, _ in CASES])
def test_set_parameters_refuses_bad_values_and_keeps_the_old_one(ros, kind, name, f):
    node = make(ros, kind)
    try:
        before = node.get_parameter(name).value
        for value in wrong_values(f):
            if isinstance(value, float) and isinstance(f.default, int) and value.is_integer():
                value = int(value)
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, (name, value)
            assert name in result.reason
            assert node.get_parameter(name).value == before
    finally:
        node.destroy_node()


def test_accepted_change_reaches_the_controller(ros):
    node = make(ros, 'controller')
    try:
        result = node.set_parameters([Parameter('adaptive_backstepping.alpha_1', value=4.0)])[0]
        assert result.successful, result.reason
        assert node.controller.params.alpha_1 == 4.0
        result = node.set_parameters([Parameter('adaptive_backstepping.m_min', value=2.0)])[0]
        assert not result.successful and 'm_min' in result.reason
        assert node.controller.params.m_min == 0.0
    finally:
        node.destroy_node()
