"""The IK node's parameters: the solver's declared once, in SolverSettings (its ``param``
fields), and carried into the solver unchanged."""

from dataclasses import fields

import numpy as np
import pytest

from roboturb_ik.closure import ClosureSettings
from roboturb_ik.ik_node import IKSettings
from roboturb_ik.solver_types import SolverSettings
from roboturb_msgs_py.params import settings_from, specs_of


def test_the_node_declares_no_solver_field_again():
    solver_fields = {f.name for f in fields(SolverSettings)}
    assert not solver_fields & set(IKSettings.__annotations__)
    node = {s.name: s.default for s in specs_of(IKSettings)}
    for s in specs_of(SolverSettings):
        assert node[s.name] == s.default


def test_parameter_values_reach_the_solver():
    values = {'ke_dt': 0.5, 'max_iterations': 3, 'closure_tolerance': 1e-12,
              'long_direction': [0.0, 2.0, 0.0], 'smooth_activation': False,
              'execution_margin': 1e-4, 'layers': [1], 'publish_layer': 1}
    solver = settings_from(IKSettings, values).solver_settings()
    assert type(solver) is SolverSettings
    assert solver.closure == ClosureSettings(0.5, 1e-12, 3)
    np.testing.assert_array_equal(solver.long_axis, [0.0, 1.0, 0.0])
    assert (solver.smooth_activation, solver.execution_margin) == (False, 1e-4)


@pytest.mark.parametrize('kw, name', [({'long_direction': (0.0, 0.0, 0.0)}, 'long_direction'),
                                      ({'ke_dt': 2.5}, 'ke_dt'),
                                      ({'max_iterations': 0}, 'max_iter')])
def test_a_bad_setting_is_refused_by_name(kw, name):
    with pytest.raises(ValueError, match=name):
        SolverSettings(**kw)
