"""The kernels' bundles passed by reference (roboturb_ik.structs): what Python reads as a
bundle's attributes is what compiled code reads and writes.
"""

import numpy as np

from roboturb_ik import decision_state as ds
from roboturb_ik.roboturb import MODE_COLLISION, RoboturbIK


def test_a_bundles_python_arrays_are_the_ones_compiled_code_reads_and_writes():
    ik = RoboturbIK()
    st = ik.new_state(np.eye(4))
    net_c, mode = st.net_c, st.mode
    before = (st.q.copy(), mode.ints.copy(), net_c.T_base.copy(), net_c.end.copy())
    first = st.save()                     # compiled: reads the state, the mode and circuit 2
    st.q[3] = 0.25                        # Python writes into the bundles' arrays
    mode.ints[ds.KIND] = MODE_COLLISION
    net_c.T_base[1, :3, 3] = (0.1, 0.2, 0.3)
    net_c.end[1] = 5
    changed = (st.q.copy(), mode.ints.copy(), net_c.T_base.copy(), net_c.end.copy())
    second = st.save()                    # compiled code sees Python's writes
    st.restore(first)                     # and Python sees compiled code's
    for a, b in zip((st.q, mode.ints, net_c.T_base, net_c.end), before):
        np.testing.assert_array_equal(a, b)
    st.restore(second)
    for a, b in zip((st.q, mode.ints, net_c.T_base, net_c.end), changed):
        np.testing.assert_array_equal(a, b)
    assert st.kind == MODE_COLLISION and st.net_c is net_c and st.mode is mode
