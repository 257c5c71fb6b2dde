"""The oracle of the compiled decision (decision_kernel.advance): Fig. 7.7 written again in
plain Python, point by point, over the same primitives (Algorithm 2, the distances, the
collision chain's frame, the self-motion). The tests solve the same paths with both and ask
for the same joints, records and switches to the bit.
"""

from __future__ import annotations

import numpy as np

from roboturb_description.scene import Plane
from roboturb_description.transforms import rxyz_angles
from roboturb_ik import collision_kernel, network_kernel
from roboturb_ik import decision_kernel as dk
from roboturb_ik import decision_state as ds
from roboturb_ik import solver_state as ss
from roboturb_ik.roboturb import RoboturbIK


class _LookAhead(Exception):
    """A free step goes inside Distmin where smooth activation has no schedule yet."""


class _Fault(Exception):
    """A decision that fails: its code and figures as decision_kernel's log holds them."""

    def __init__(self, code: int, figures: dict) -> None:
        super().__init__(ds.FAULT_TEXT[code])
        self.code, self.figures = code, figures

    @property
    def capped(self) -> bool:
        return (self.code in (ds.FREE_FAILED, ds.HELD_FAILED)
                and self.figures.get(ds.F_STATUS) == network_kernel.CAP)


def _failed(code, status, it, pos, rot, **more) -> _Fault:
    figures = {ds.F_STATUS: status, ds.F_IT: it, ds.F_POS: pos, ds.F_ROT: rot}
    figures.update({getattr(dk, k): v for k, v in more.items()})
    return _Fault(code, figures)


class PythonIK(RoboturbIK):
    """RoboturbIK with every point decided here, in Python, instead of in the kernels."""

    def _run(self, st, goals, i, out, schedule):
        rec, hist = out
        log = ds.new_log(16 * (len(goals) - i) + 16)
        events: list = []
        code = ds.DONE
        for k in range(i, len(goals)):
            if hist is not None:
                ds.save(hist, k, st.state, st.mode, st.net_c)
            start, n_events = st.save(), len(events)
            try:
                it, pos, rot, have_free = self._advance(st, goals[k], k, schedule, events)
            except (_LookAhead, _Fault) as e:
                st.restore(start)
                del events[n_events:]
                code = ds.LOOKAHEAD if isinstance(e, _LookAhead) else e.code
                if isinstance(e, _Fault):
                    for key, v in e.figures.items():
                        log.fault[key:key + np.size(v)] = v
                i = k
                break
            self._record(st, rec, k, (it, pos, rot, have_free), schedule)
            i = k + 1
        for n, ev in enumerate(events):
            log.events[n] = ev
        log.count[0] = len(events)
        return i, code, log

    def _one_point(self, st, goals, i, rec, log):
        j, code, one = self._run(st, goals[:i + 1], i, (rec, None), self._schedule(None))
        log.fault[:] = one.fault
        return j, code

    def _record(self, st, rec, k, step, schedule) -> None:
        it, pos, rot, have_free = step
        rec.q[k], rec.cp[k], rec.cr[k], rec.it[k] = st.q[ss.Q_ROBOT], pos, rot, it
        rec.mode[k], rec.Ns[k] = st.kind, st.Ns
        if not self.walls:
            return
        rec.D[k] = self.distances(st.B)
        rec.d[k] = rec.D[k, 0].min()
        if have_free:
            rec.qfree[k] = self._trial_q[ss.Q_ROBOT]
        if st.kind != ss.MODE_FREE:
            rec.pair[k] = st.pair
            if have_free:
                rec.dfree[k] = self._trial_D[st.pair]
        elif schedule.smooth and k >= schedule.to:
            schedule.d_free[k] = rec.D[k]
        two = st.kind == ss.MODE_TWO_PAIRS
        rec.pair2[k] = st.mode.ints[[ds.PAIR2_P, ds.PAIR2_W]] if two else -1
        if st.kind >= ss.MODE_TWO_PAIRS:
            rec.Ns2[k] = self._Ns2

    # --- Fig. 7.7 ------------------------------------------------------------------------
    def _advance(self, st, goal, i, schedule, events):
        start, n_events = st.save(), len(events)
        st.mode.floats[ds.FRAC] = 1.0
        try:
            return self._step(st, goal, i, schedule, events)
        except _Fault as e:
            if not e.capped:
                raise
            error = e
        for parts in (2, 4, 8):
            st.restore(start)
            del events[n_events:]
            delta = ss.wrap_delta(goal - st.q[ss.Q_TRAJ])
            origin = st.q[ss.Q_TRAJ].copy()
            try:
                total = 0
                for k in range(1, parts + 1):
                    st.mode.floats[ds.FRAC] = k / parts
                    it, pos, rot, _ = self._step(st, origin + delta * k / parts, i, schedule,
                                                 events)
                    total += it
                st.mode.floats[ds.FRAC] = 1.0
                return total, pos, rot, False
            except _Fault as e:
                if not e.capped:
                    raise
                error = e
        error.figures[ds.F_SUBSTEPS] = 1.0
        raise error

    def _step(self, st, goal, i, schedule, events):
        s = self.settings
        ints, floats = st.mode.ints, st.mode.floats
        dtraj = ss.wrap_delta(goal - st.q[ss.Q_TRAJ])
        # held joint 7
        dtraj[st.net_f.prim[:6] != np.arange(ss.Q_TRAJ.start, ss.Q_TRAJ.stop)] = 0.0
        dp = st.T_tb[:3, :3] @ dtraj[:3]
        dq_free = np.concatenate([dtraj, [s.long_axis @ dp
                                          + s.rail_return * self._rail_gap(st, st.rail_offset)]])
        self._rail = dq_free[6]
        if not (self.walls and st.use_walls):
            status, it, pos, rot = self._integrate(st, dq_free, st.net_f)
            if status != network_kernel.OK:
                raise _failed(ds.FREE_FAILED, status, it, pos, rot)
            return it, pos, rot, False
        smooth = schedule.smooth and i >= 0
        kind = st.kind
        if kind == ss.MODE_COLLISION and ints[ds.SKIP] > 0 and not smooth:
            ints[ds.SKIP] -= 1
            status = -1
        else:
            status, it, pos, rot = self._try_free(st, dq_free)
        D_free = self.distances(self._trial_B) if status == network_kernel.OK else None
        self._trial_D = D_free
        allowed = self._allowed(st, i, schedule, smooth)
        hold = None if D_free is None else self._pair_to_hold(D_free, i, schedule, smooth,
                                                                  allowed)
        if (smooth and hold is not None and i >= schedule.to and D_free[hold] < s.distmin
                and not self._fixed_point(st, hold[0])):
            raise _LookAhead()
        if hold is not None and smooth and D_free.min() >= s.distmin:
            saved, n_events = st.save(), len(events)
            try:
                held = self._activate_and_hold(st, dtraj, hold, i, allowed, events)
                if self.distances(st.B).min() < s.distmin - 1e-9:
                    raise _Fault(ds.TWO_PAIRS, {})
                return (*held, True)
            except _Fault:
                st.restore(saved)
                del events[n_events:]
                hold = None
        if D_free is not None and hold is None:
            self._keep_free(st, i, events)
            return it, pos, rot, True
        if status not in (network_kernel.OK, -1) and kind == ss.MODE_FREE:
            raise _failed(ds.FREE_FAILED, status, it, pos, rot)
        if D_free is not None and kind == ss.MODE_COLLISION and not smooth:
            d_free = D_free[st.pair]
            if np.isfinite(floats[ds.LAST_D_FREE]):
                rate = abs(d_free - floats[ds.LAST_D_FREE])
                ints[ds.SKIP] = int(min(4, 0.5 * (s.distmin - d_free) / max(rate, 1e-12)))
            floats[ds.LAST_D_FREE] = d_free
        saved = (st.q.copy(), st.B.copy(), st.Ns.copy())
        self._saved = st.save()
        it, pos, rot = self._activate_and_hold(st, dtraj, hold, i, allowed, events)
        D = self.distances(st.B)
        D[st.pair] = np.inf
        if D.min() >= s.distmin - 1e-9:
            return it, pos, rot, D_free is not None
        return (*self._hold_other(st, dtraj, D, saved, i, events), D_free is not None)

    def _integrate(self, st, dq_p, net):
        return network_kernel.integrate(st.q, dq_p, self._robot, net,
                                        self._kernel_step(st.rail_offset), st.Ns, st.B)

    def _try_free(self, st, dq_p):
        """One free-mode step from the state into the trial buffers (the state is kept)."""
        q = st.q.copy()
        if st.kind != ss.MODE_FREE:
            Tc = st.B[self.carriage_body]
            q[ss.Q_CHAIN_POS] = Tc[:3, 3]
            q[ss.Q_CHAIN_ROT] = rxyz_angles(Tc[:3, :3])
        self._trial_q, self._trial_Ns, self._trial_B = q, np.empty((12, 12)), np.empty_like(st.B)
        return network_kernel.integrate(q, dq_p, self._robot, st.net_f,
                                        self._kernel_step(st.rail_offset), self._trial_Ns,
                                        self._trial_B)

    def _keep_free(self, st, i, events):
        st.mode.floats[ds.LAST_D_FREE] = np.nan
        if st.kind != ss.MODE_FREE:
            events.append((i, ds.EV_FREE, -1, -1))
            st.mode.ints[ds.KIND] = ss.MODE_FREE
        st.q[:], st.B[:], st.Ns[:] = self._trial_q, self._trial_B, self._trial_Ns

    def _allowed(self, st, i, schedule, smooth):
        distmin = self.settings.distmin
        if not smooth:
            return np.full((len(self.points), len(self.walls)), distmin)
        a = np.maximum(schedule.target[i], distmin)
        frac = st.mode.floats[ds.FRAC]
        if frac < 1.0:
            before = np.maximum(schedule.target[i - 1], distmin)
            a = before + frac * (a - before)
        return a

    def _pair_to_hold(self, D, i, schedule, smooth, allowed):
        s = self.settings
        if D.min() < s.distmin:
            pair = np.unravel_index(int(np.argmin(D)), D.shape)
            return int(pair[0]), int(pair[1])
        if not smooth or not np.any(allowed > s.distmin):
            return None
        target = schedule.target[i]
        pair = np.unravel_index(int(np.argmax(np.where(np.isfinite(target), target - D,
                                                        -np.inf))), D.shape)
        return int(pair[0]), int(pair[1])

    def _activate_and_hold(self, st, dtraj, hold, i, allowed, events):
        if st.kind != ss.MODE_COLLISION:
            hold = st.pair if hold is None else hold          # two pairs: the first alone
            by_roll = st.kind == ss.MODE_ROLL and st.pair == hold
            self._activate(st, hold, np.nan if self._trial_D is None else self._trial_D[hold])
            if not (by_roll and st.kind == ss.MODE_ROLL):
                events.append((i, ds.EV_ROLL if st.kind == ss.MODE_ROLL else ds.EV_COLLISION,
                               *hold))
            st.mode.ints[ds.SKIP] = 0
            st.mode.floats[ds.LAST_D_FREE] = np.nan
        st.mode.floats[ds.TARGET] = allowed[st.pair]
        return self._hold_pair(st, dtraj)

    def _hold_pair(self, st, dtraj):
        return self._hold_roll(st, dtraj) if st.kind == ss.MODE_ROLL else self._hold(st, dtraj)

    def _activate(self, st, pair, d):
        ends = np.empty((len(self.points), 2, 3))
        collision_kernel.self_motion(st.q[:7], self._kernel_solver(0.0), self._tool_net, ends)
        n = np.empty(3)
        s = collision_kernel.wall_normal_at(st.B, self._walls(), pair[0], pair[1], n)
        v = (1.0 - s) * ends[pair[0], 0] + s * ends[pair[0], 1]
        if abs(n @ v) < 0.02 * max(1.0, float(np.linalg.norm(v))):
            self._cannot = _failed(ds.UNCONTROLLABLE, 0, 0, 0.0, 0.0, F_P1=pair[0],
                                   F_W1=pair[1], F_VALUE=d, F_V=v, F_N=n)
            if not self.two_pairs:
                raise self._cannot
            st.hold(pair)
            st.mode.ints[ds.KIND] = ss.MODE_ROLL
            return
        collision_kernel.set_collision(st.state, pair[0], pair[1],
                                       self._kernel_solver(st.rail_offset), st.net_c)
        st.hold(pair)

    def _hold(self, st, dtraj):
        floats, distmin = st.mode.floats, self.settings.distmin
        if self._follows(st.pair):          # a curved wall or a sliding point: where it is now
            collision_kernel.set_collision(st.state, st.pair[0], st.pair[1],
                                           self._kernel_solver(st.rail_offset), st.net_c)
        before = (st.q.copy(), st.B.copy(), st.Ns.copy())
        status, it, pos, rot = self._integrate(
            st, np.concatenate([dtraj, [floats[ds.TARGET] + self.radii[st.pair[0]]
                                  - st.q[ss.I_COLLISION_PZ]]]), st.net_c)
        if status != network_kernel.OK and floats[ds.TARGET] > distmin:
            st.q[:], st.B[:], st.Ns[:] = before
            floats[ds.TARGET] = distmin
            status, it, pos, rot = self._integrate(
                st, np.concatenate([dtraj, [distmin + self.radii[st.pair[0]]
                                  - st.q[ss.I_COLLISION_PZ]]]), st.net_c)
        if status == network_kernel.OK and self._follows(st.pair):
            status, more, pos, rot = self._on_the_band(st, dtraj, (pos, rot))
            it += more
        if status != network_kernel.OK:
            raise _failed(ds.HELD_FAILED, status, it, pos, rot, F_P1=st.pair[0],
                          F_W1=st.pair[1])
        return it, pos, rot

    def _follows(self, pair) -> bool:
        # a curved wall or a sliding point (a segment's second end), from the scene itself
        return not isinstance(self.walls[pair[1]], Plane) or self.ends_b[pair[0]] is not None

    def _on_the_band(self, st, dtraj, closure):
        """decision_kernel._on_the_band: the held step corrected on the band's tangent plane
        where the point is now, the trajectory chain's goal unchanged."""
        it, (pos, rot) = 0, closure
        radius = self.radii[st.pair[0]]
        for _ in range(ds.BAND_PASSES):
            collision_kernel.set_collision(st.state, st.pair[0], st.pair[1],
                                           self._kernel_solver(st.rail_offset), st.net_c)
            miss = st.mode.floats[ds.TARGET] + radius - st.q[ss.I_COLLISION_PZ]
            if abs(miss) <= ds.BAND_TOL:
                break
            status, more, pos, rot = self._integrate(
                st, np.concatenate([np.zeros(len(dtraj)), [miss]]), st.net_c)
            it += more
            if status != network_kernel.OK:
                return status, it, pos, rot
        return network_kernel.OK, it, pos, rot

    def _hold_other(self, st, dtraj, D, saved, i, events):
        first = st.pair
        other = np.unravel_index(int(np.argmin(D)), D.shape)
        other = (int(other[0]), int(other[1]))
        st.q[:], st.B[:], st.Ns[:] = saved
        try:
            self._activate(st, other, D[other])
            st.mode.floats[ds.TARGET] = self.settings.distmin
            it, pos, rot = self._hold_pair(st, dtraj)
        except _Fault:
            if not self.two_pairs:
                raise
            return self._both(st, dtraj, (first, other), i, events)
        D2 = self.distances(st.B)
        if D2[first] >= self.settings.distmin - 1e-9:
            events.append((i, ds.EV_OTHER, *other))
            return it, pos, rot
        if self.two_pairs:
            return self._both(st, dtraj, (first, other), i, events)
        raise _failed(ds.TWO_PAIRS, 0, it, pos, rot, F_P1=first[0], F_W1=first[1],
                      F_P2=other[0], F_W2=other[1], F_VALUE=min(D[other], D2[first]))

    # --- two pairs held (two_pairs_kernel) ----------------------------------------------------
    def _both(self, st, dtraj, pairs, i, events):
        st.restore(self._saved)
        ints = st.mode.ints
        before = {(int(ints[ds.PAIR_P]), int(ints[ds.PAIR_W])),
                  (int(ints[ds.PAIR2_P]), int(ints[ds.PAIR2_W]))}
        same = st.kind == ss.MODE_TWO_PAIRS and before == set(pairs)
        ints[ds.KIND] = ss.MODE_TWO_PAIRS
        ints[[ds.PAIR_P, ds.PAIR_W, ds.PAIR2_P, ds.PAIR2_W]] = [*pairs[0], *pairs[1]]
        ints[ds.SKIP] = 0
        st.mode.floats[ds.LAST_D_FREE] = np.nan
        st.mode.floats[ds.TARGET] = self.settings.distmin
        it, pos, rot = self._hold_two(st, dtraj, pairs)
        D = self.distances(st.B)
        for pair in pairs:
            D[pair] = np.inf
        if D.min() < self.settings.distmin - 1e-9:
            at = np.unravel_index(int(np.argmin(D)), D.shape)
            raise _failed(ds.THIRD_PAIR, 0, it, pos, rot, F_P1=at[0], F_W1=at[1],
                          F_VALUE=D[at])
        if same:
            while events and events[-1][0] == i and events[-1][1] != ds.EV_TWO:
                events.pop()
        else:
            events.append((i, ds.EV_TWO, *pairs[1]))
        return it, pos, rot

    def _hold_two(self, st, dtraj, pairs):
        """two_pairs_kernel.hold_three of two pairs: circuits 2 and 3 on the pairs, both p_z
        driven to the target, the torch's roll (joint 7) secondary."""
        net2, target = st.net_2, st.mode.floats[ds.TARGET]
        q2 = np.zeros(ss.N_STATE_TWO)
        q2[:ss.N_STATE] = st.q
        self._Ns2 = np.empty((18, 18))
        radii = [self.radii[p] for p, _ in pairs]
        it, status = 0, network_kernel.OK
        for k in range(ds.BAND_PASSES + 1):
            for slot, pair in ((1, pairs[0]), (2, pairs[1])):
                self._set_chain(st, q2, pair, slot, st.net_2)
            miss1 = target + radii[0] - q2[ss.I_COLLISION_PZ]
            miss2 = target + radii[1] - q2[ss.I_COLLISION2_PZ]
            if k > 0 and max(abs(miss1), abs(miss2)) <= ds.BAND_TOL:
                break
            dq = np.r_[dtraj[:5] if k == 0 else np.zeros(5), miss2, miss1]
            status, more, pos, rot = network_kernel.integrate(
                q2, dq, self._robot, net2, self._kernel_step(st.rail_offset), self._Ns2, st.B)
            it += more
            if status != network_kernel.OK:
                break
        if status != network_kernel.OK:
            raise _failed(ds.HELD_FAILED, status, it, pos, rot, F_P1=pairs[0][0],
                          F_W1=pairs[0][1], F_P2=pairs[1][0], F_W2=pairs[1][1])
        st.q[:] = q2[:ss.N_STATE]
        st.net_c.end[1] = net2.end[1]
        st.net_c.T_base[1], st.net_c.T_end[1] = net2.T_base[1], net2.T_end[1]
        rows = 6 * len(st.net_c.end)
        N, qe, Ne = np.empty((rows, ss.N_STATE)), np.empty(rows), np.empty((rows, rows))
        network_kernel.evaluate(st.q, self._robot, st.net_c, N, qe, Ne, st.B)
        st.Ns[:] = N[:, st.net_c.sec]
        return it, pos, rot

    def _set_chain(self, st, q2, pair, slot, net3):
        """The collision chain of ``pair`` into slot ``slot`` of the three-circuit network
        ``net3`` and its joints into q2, by collision_kernel.set_collision on a copy of
        circuit 2."""
        net = network_kernel.new_net(st.net_c.T_base.copy(), st.net_c.end.copy(),
                                 st.net_c.T_end.copy(), st.net_c.prim, st.net_c.sec)
        q = q2[:ss.N_STATE].copy()
        collision_kernel.set_collision((q, st.B, st.Ns.copy()), pair[0], pair[1],
                                       self._kernel_solver(st.rail_offset), net)
        net3.T_base[slot], net3.T_end[slot] = net.T_base[1], net.T_end[1]
        net3.end[slot] = net.end[1]
        q2[13 + 6 * (slot - 1):19 + 6 * (slot - 1)] = q[13:19]

    def _hold_roll(self, st, dtraj):
        """two_pairs_kernel.hold_three by the roll: circuit 2 the carriage chain (the rail's step),
        circuit 3 the pair's collision chain, joint 7 secondary."""
        target, pair = st.mode.floats[ds.TARGET], st.pair
        Tc = st.B[self.carriage_body]
        q2 = np.zeros(ss.N_STATE_TWO)
        q2[:ss.N_STATE] = st.q
        q2[ss.Q_CHAIN_POS], q2[ss.Q_CHAIN_ROT] = Tc[:3, 3], rxyz_angles(Tc[:3, :3])
        self._Ns2 = np.empty((18, 18))
        it, status = 0, network_kernel.OK
        for k in range(ds.BAND_PASSES + 1):
            self._set_chain(st, q2, pair, 2, st.net_r)
            miss = target + self.radii[pair[0]] - q2[ss.I_COLLISION2_PZ]
            if k > 0 and abs(miss) <= ds.BAND_TOL:
                break
            dq = np.r_[dtraj[:5] if k == 0 else np.zeros(5), miss, self._rail if k == 0 else 0]
            status, more, pos, rot = network_kernel.integrate(
                q2, dq, self._robot, st.net_r, self._kernel_step(st.rail_offset), self._Ns2,
                st.B)
            it += more
            if status != network_kernel.OK:
                break
        if status == network_kernel.SINGULAR:
            raise self._cannot
        if status != network_kernel.OK:
            raise _failed(ds.HELD_FAILED, status, it, pos, rot, F_P1=pair[0], F_W1=pair[1],
                          F_P2=-1)
        st.q[:] = q2[:ss.N_STATE]
        rows = 6 * len(st.net_f.end)
        N, qe, Ne = np.empty((rows, ss.N_STATE)), np.empty(rows), np.empty((rows, rows))
        network_kernel.evaluate(st.q, self._robot, st.net_f, N, qe, Ne, st.B)
        st.Ns[:] = N[:, st.net_f.sec]
        return it, pos, rot
