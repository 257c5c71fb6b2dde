"""The reference of an accepted trajectory at a time: its polynomial segments evaluated
(compiled; the driver's position and contact loops share it).
"""

from __future__ import annotations

import numpy as np

from roboturb_description.jit import kernel


@kernel
def reference_at(times, coeffs, final, t, q, qd, qdd):
    """The trajectory's position, velocity, acceleration at t (written into q, qd, qdd) from
    its polynomial segments; True once t is past the end (then the final point, at rest).
    """
    n = q.shape[0]
    S = coeffs.shape[0]
    if t >= times[S]:
        for j in range(n):
            q[j] = final[j]
            qd[j] = 0.0
            qdd[j] = 0.0
        return True
    k = np.searchsorted(times, t, side='right') - 1
    if k < 0:
        k = 0
    x = t - times[k]
    for j in range(n):
        c = coeffs[k, :, j]
        q[j] = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))))
        qd[j] = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])))
        qdd[j] = 2 * c[2] + x * (6 * c[3] + x * (12 * c[4] + x * 20 * c[5]))
    return False
