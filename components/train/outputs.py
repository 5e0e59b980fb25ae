"""The outputs an LTD engineer reads from any train run, shared by ``ltd simulate``,
the studies and the tests (so that none of them imports another's module).

* :func:`series`: selected named quantities over the output grid, computed on demand
  (only those names, in chunks of time: ltdmodel.solvers.outputs);
* :func:`stop_time`: the first (interpolated) time a speed falls below a threshold;
* :func:`force_extremes`: the largest draft (tension) and buff (compression) force of a
  run, each with its coupling, time and position along the train, and the envelope
  (max draft and max buff of every coupling);
* :func:`run_warnings`: the warnings of a run, each stated once with the condition under
  which it fires (checked on the output grid; docs/user-guide.md, "Warnings", lists them):

  - over-speed: a vehicle faster than its type's ``max_speed_kmh``;
  - route: the head past the end of the route, or the tail before its start (whatever
    the route's grade and curvature; a route of single points has no ends);
  - coupler: a coupler force beyond the solid-stop force of the coupling's draft gears
    (their impedance: the force at full travel), or a draft force beyond the rated
    strength of its couplers (catalogue ``coupler_strength_kN``);
  - schedule / brake: a command that does not take effect within the run (a time at or
    after its end, a position the head never reaches);
  - brake: an application while an auxiliary reservoir is still more than
    RECHARGE_MARGIN below the charged pipe, and a run that ends after a release with
    a reservoir not recharged (trains with brake commands).

Couplings are numbered 1 .. n-1 from the head: coupling k is behind vehicle k (between
vehicles k and k+1), at ``coupling_positions(train)[k - 1]`` m behind the head's front.
Forces are tension positive; buff forces are reported as positive magnitudes
(``max_buff_kN``), their sign given by the name.
"""

import functools

import numpy as np

#: m/s: "stopped" (a smooth model never reaches exactly 0)
STOP_SPEED = 0.01


def series(res, names, values=None):
    """Selected named quantities over res.t (rows in the order of names), computed on
    demand from the run's states, only these names (``Result.evaluate``); ``values``:
    name -> row already evaluated (:func:`state_rows`, a summary's pass), used when it
    holds every name."""
    names = list(names)
    if values is not None and all(n in values for n in names):
        return np.array([values[n] for n in names]).reshape(len(names), res.t.size)
    return res.evaluate(names)


def state_rows(res, names):
    """name -> row of ``names`` over res.t: a state's the trajectory's own row (a view: no
    copy of it), any other name's from one evaluation of the others."""
    index = res.model._sindex
    out = {n: res.x[index[n]] for n in names if n in index}
    rest = [n for n in dict.fromkeys(names) if n not in out]
    if rest:
        out.update(zip(rest, res.evaluate(rest)))
    return out


class Peaks:
    """Per row: the largest value over the output times seen and the index of its first
    time, as ``np.argmax`` of the whole row gives them (a NaN counts as the largest),
    gathered chunk by chunk (:class:`Reduction`).  ``magnitude``: of the rows' absolute
    values."""

    def __init__(self, magnitude=False):
        self.magnitude = magnitude
        self.value = self.index = None

    def add(self, a, A):
        """The rows ``A`` over the output times from ``a`` on."""
        if self.magnitude:
            A = np.abs(A)
        k = np.argmax(A, axis=1)
        self._update(A[np.arange(A.shape[0]), k], k + a)

    def _update(self, value, index):
        if self.value is None:
            self.value, self.index = value, index
            return
        # later times win only when larger (np.argmax's first occurrence), a NaN over a number
        later = (value > self.value) | (np.isnan(value) & ~np.isnan(self.value))
        self.value = np.where(later, value, self.value)
        self.index = np.where(later, index, self.index)

    def merge(self, later):
        if later.value is not None:
            self._update(later.value, later.index)
        return self

    def argmax(self):
        """(row, time index) of the largest value of all rows: ``np.argmax`` of the rows as
        one array, unravelled (the first row holding it, its first time)."""
        j = int(np.argmax(self.value))
        return j, int(self.index[j])


class Reduction:
    """One chunked pass of a summary over the output times ``a..b`` of some named
    quantities (``Selection.reduce``): ``keep``, names whose rows are kept at every time
    (``rows``: name -> row; ``stop``: room for them up to that time, where the reduction
    of the times after ``b`` is merged), and ``peaks``, {key: (names, magnitude)}: their
    :class:`Peaks` (``peaks[key]``), without keeping the rows."""

    def __init__(self, names, keep, peaks, a, b, stop=None):
        at = {n: i for i, n in enumerate(names)}
        self.keep = list(keep)
        self._keep = [at[n] for n in self.keep]
        self._peaks = {key: [at[n] for n in ns] for key, (ns, _) in peaks.items()}
        self.peaks = {key: Peaks(magnitude) for key, (_, magnitude) in peaks.items()}
        self.a = a
        # room for the kept rows up to ``stop`` (the run's end): the later part merges in place
        self.kept = np.empty((len(self._keep), (b if stop is None else stop) - a))

    @classmethod
    def run(cls, res, keep=(), peaks=None, workers=None):
        """The reduction of ``res`` over all its output times (class docstring)."""
        peaks = peaks or {}
        names = list(dict.fromkeys([*keep, *(n for ns, _ in peaks.values() for n in ns)]))
        n = res.t.size
        return res.selection(names).reduce(
            res, lambda a, b: cls(names, keep, peaks, a, b, n), workers)

    def add(self, a, b, Y):
        self.kept[:, a - self.a:b - self.a] = Y[self._keep]
        for key, rows in self._peaks.items():
            if rows:
                self.peaks[key].add(a, Y[rows])

    def merge(self, later):
        a, b = later.a - self.a, later.a - self.a + later.kept.shape[1]
        if b <= self.kept.shape[1]:
            self.kept[:, a:b] = later.kept
        else:
            self.kept = np.concatenate([self.kept[:, :a], later.kept], axis=1)
        for key, peaks in self.peaks.items():
            peaks.merge(later.peaks[key])
        return self

    @property
    def rows(self):
        return dict(zip(self.keep, self.kept))


def stop_time(t, v, speed=STOP_SPEED):
    """First time (interpolated) at which v falls below speed; nan if it never does."""
    below = np.flatnonzero(v < speed)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return float(t[0])
    return float(np.interp(speed, [v[k], v[k - 1]], [t[k], t[k - 1]]))


def coupling_positions(train):
    """Distance (m) of each coupling behind the head's front (unstretched lengths)."""
    lengths = np.array([t.length for t in train.types])
    return np.cumsum(lengths)[:-1]


def force_extremes(train, t, F):
    """Largest draft and buff of a run.  F: coupler forces (N), one row per coupling
    (head first), one column per time of t.  Returns a JSON-able dict (kN, s, m) and
    the envelope arrays ``envelope_draft_kN`` / ``envelope_buff_kN`` (>= 0).  An extreme
    that does not exist (no coupling ever in draft, or never in buff: no force > 0 of
    that sign at any output time) is None in all four of its keys."""
    pos = coupling_positions(train)
    out = {}
    for kind, sign in (("draft", 1.0), ("buff", -1.0)):
        G = F if sign > 0 else -F  # 1.0 * F is F: no copy of every force at every time
        j, k = np.unravel_index(int(np.argmax(G)), G.shape)
        found = bool(G[j, k] > 0.0)
        out[f"max_{kind}_kN"] = float(G[j, k] / 1e3) if found else None
        out[f"max_{kind}_coupling"] = int(j + 1) if found else None
        out[f"max_{kind}_time_s"] = float(t[k]) if found else None
        out[f"max_{kind}_position_m"] = float(pos[j]) if found else None
        out[f"envelope_{kind}_kN"] = (np.maximum(G.max(axis=1), 0.0) / 1e3).tolist()
    return out


def run_warnings(train, t, V, s_head, res=None, F=None):
    """(messages, over-speed records) of a run: every warning of the list in the module
    docstring (docs/user-guide.md, "Warnings").  V: vehicle speeds (m/s), one row per
    vehicle; s_head: the head's track position (m) over t; F: coupler forces (N), one
    row per coupling (the coupler-force warnings); res: the Result (the commands'
    parameter values in this run, the brake's recharge warnings)."""
    messages, records = overspeed_warnings(train, t, V)
    messages += route_warnings(train, t, s_head)
    if F is not None and train.couplings:
        messages += coupler_warnings(train, t, F)
    if res is not None:
        messages += command_warnings(train, t, s_head, V[0], res)
        messages += recharge_warnings(train, t, res, s_head)
    return messages, records


def overspeed_warnings(train, t, V):
    """Over-speed: some vehicle faster than its type's ``max_speed_kmh`` at an output
    time; one message per vehicle type, with a record of the details."""
    messages, records = [], []
    by_type = {}
    for k, vt in enumerate(train.types):
        if vt.max_speed is None:
            continue
        over = np.flatnonzero(V[k] > vt.max_speed)
        if over.size:
            by_type.setdefault(vt.name, []).append((k, int(over[0])))
    for name, hits in by_type.items():
        vt = next(t for t in train.types if t.name == name)
        k, i = min(hits, key=lambda h: t[h[1]])
        peak = max(float(V[j].max()) for j, _ in hits)
        rec = {"type": name, "max_speed_kmh": vt.max_speed * 3.6, "vehicle": k + 1,
               "time_s": float(t[i]), "peak_kmh": peak * 3.6, "vehicles": len(hits)}
        records.append(rec)
        messages.append(f"over-speed: {len(hits)} {name} vehicle(s) above their maximum "
                        f"speed {rec['max_speed_kmh']:.0f} km/h, first vehicle {k + 1} at "
                        f"t = {rec['time_s']:.1f} s; highest {rec['peak_kmh']:.1f} km/h")
    return messages, records


def route_warnings(train, t, s_head):
    """Leaving the route, whatever its grade and curvature: the head past the end of the
    route, or the tail before its start, at an output time."""
    extent = train.track.extent()
    if extent is None:
        return []
    start, end = extent
    messages = []
    beyond = np.flatnonzero(s_head > end)
    if beyond.size:
        messages.append(f"route: the head ran past the end of the route ({end:.0f} m) at "
                        f"t = {t[beyond[0]]:.1f} s; beyond it the last gradient and "
                        "curvature continue")
    before = np.flatnonzero(s_head - train.length < start)
    if before.size:
        messages.append(f"route: the tail was before the start of the route "
                        f"({start:.0f} m) at t = {t[before[0]]:.1f} s; there the first "
                        "gradient and curvature apply")
    return messages


def coupling_limits(train):
    """Per coupling (head first): (solid-stop force N, gear name), the smaller impedance
    (force at full travel on the loading curve) of its two draft gears, and (rated
    strength N, vehicle type name), the smaller ``coupler_strength_kN`` of the two
    vehicles' catalogue types, or (None, None) if neither has one."""
    out = []
    for k, (front, rear, _model) in enumerate(train._units):
        gear = min((front, rear), key=lambda g: g.impedance)
        rated = [(vt.coupler_strength, vt.name) for vt in train.types[k:k + 2]
                 if vt.coupler_strength is not None]
        out.append(((gear.impedance, gear.name), min(rated) if rated else (None, None)))
    return out


def coupler_warnings(train, t, F):
    """A coupler force beyond what the coupling can take, at an output time: |force| above
    the solid-stop force of its draft gears (draft or buff: a gear at full travel is on
    its solid stop), or a draft force above the rated (static tensile failure) strength of
    its couplers.  One message each, with the number of couplings and the largest case:
    coupling, force and time."""
    limits = coupling_limits(train)
    messages = []
    solid = np.array([s for (s, _), _ in limits])[:, None]
    A = np.abs(F)
    over = A > solid
    if over.any():
        A[~over] = 0.0  # np.where(over, |F|, 0) in place: one array of F's size, not two
        j, i = _largest(A)
        kind = "draft" if F[j, i] > 0 else "buff"
        (limit, gear), _ = limits[j]
        messages.append(f"coupler: {int(over.any(axis=1).sum())} coupling(s) beyond the "
                        "force at which a draft gear reaches full travel (its solid stop); "
                        f"largest: coupling {j + 1}, {abs(F[j, i]) / 1e3:.0f} kN ({kind}) at "
                        f"t = {t[i]:.2f} s, against {limit / 1e3:.0f} kN ({gear} at full "
                        "travel)")
    del A
    rated = np.array([np.inf if r is None else r for _, (r, _) in limits])[:, None]
    over = F > rated
    if over.any():
        j, i = _largest(np.where(over, F, 0.0))
        _, (limit, vtype) = limits[j]
        messages.append(f"coupler: {int(over.any(axis=1).sum())} coupling(s) in draft beyond "
                        "their couplers' rated strength; largest: coupling "
                        f"{j + 1}, {F[j, i] / 1e3:.0f} kN at t = {t[i]:.2f} s, against "
                        f"{limit / 1e3:.0f} kN (the {vtype} coupler's static tensile "
                        "failure load)")
    return messages


def _largest(A):
    j, i = np.unravel_index(int(np.argmax(A)), A.shape)
    return int(j), int(i)


def _run_value(res, name, default):
    """A parameter's value in this run (it may have been changed with params=)."""
    return res.param(name) if name in res.model.parameter_names else default


def _effect_time(t, trigger, time=None, position=None):
    """When a command takes effect within the run: its time if before the end of the run,
    or the first output time at which ``trigger`` (a track position over t, m) reaches
    its position; None if neither happens."""
    if time is not None:
        return time if time < t[-1] else None
    reached = np.flatnonzero(trigger >= position)
    return float(t[reached[0]]) if reached.size else None


def command_warnings(train, t, s_head, v_head, res):
    """A schedule or brake command that does not take effect within the run: a time at
    or after the end of the run, or a position the head never reaches (for a command to a
    remote group only, its radio lag ``slave_lag`` included, as the model applies it)."""
    messages = []
    end = f"the end of the run (t = {t[-1]:g} s)"
    for i, c in enumerate(getattr(train, "schedule_commands", []), start=1):
        lag = 0.0
        if c.group is not None and c.group != "master":
            lag = _run_value(res, "slave_lag", 0.0)
        lagged = f" + {lag:g} s radio lag of '{c.group}'" if lag else ""
        what = f"schedule: command {i} {c.describe()} did not take effect: "
        if c.time is not None:
            T = _run_value(res, f"effort_t{i}", c.time)
            if _effect_time(t, None, time=T + lag) is None:
                messages.append(f"{what}t = {T:g} s{lagged} is not before {end}")
        else:
            X = _run_value(res, f"effort_x{i}", c.position)
            if _effect_time(t, s_head - lag * v_head, position=X) is None:
                messages.append(f"{what}{_not_reached(X, s_head, lagged, end)}")
    for i, c in enumerate(getattr(train, "brake_commands", None) or [], start=1):
        if c.time is not None:
            T = _run_value(res, f"brake_t{i}", c.time)
            if _effect_time(t, None, time=T) is None:
                messages.append(f"brake: command {i} ({c.kind!r} at t = {T:g} s) did not "
                                f"take effect: it is not before {end}")
        else:
            X = _run_value(res, f"brake_x{i}", c.position)
            if _effect_time(t, s_head, position=X) is None:
                messages.append(f"brake: command {i} ({c.kind!r} at {X:g} m) did not take "
                                f"effect: {_not_reached(X, s_head, '', end)}")
    return messages


def _not_reached(X, s_head, lagged, end):
    if lagged and s_head.max() >= X:
        return f"the head passed {X:g} m, but not{lagged} before {end}"
    return f"the head never reached {X:g} m before {end} (it got to {s_head.max():.0f} m)"


#: Pa: an auxiliary reservoir this far below the charged pipe is "not recharged"
RECHARGE_MARGIN = 10e3


def recharge_warnings(train, t, res, s_head=None):
    """A service or emergency application while some auxiliary reservoir is still more than
    RECHARGE_MARGIN below the charged pipe pressure (it gives a weaker brake: the reservoir
    ran down in the last application), and a run that ends after a release with the
    reservoirs not recharged.  Only for trains with brake commands (control valves); a
    command by position counts from the first output time the head has passed it, and a
    command that does not take effect within the run does not count."""
    commands = getattr(train, "brake_commands", None)
    if not commands:
        return []
    names = [f"{b.name}.aux_deficit" for b in train.brakes]
    if not names or (names[0] not in res.model.state_names and names[0] not in res):
        return []
    if s_head is None:
        s_head = res["s_head"]
    rows = state_rows(res, names)  # the reservoirs' states: rows of the trajectory
    D = [rows[n] for n in names]
    worst = functools.reduce(np.maximum, D)

    def deficits(i):
        return np.array([d[i] for d in D])
    out, released = [], False
    for n, c in enumerate(commands, start=1):
        if c.kind == "independent":
            continue
        if c.time is not None:
            when = _effect_time(t, None, time=_run_value(res, f"brake_t{n}", c.time))
        else:
            when = _effect_time(t, s_head, position=_run_value(res, f"brake_x{n}", c.position))
        if when is None:
            continue
        if c.kind == "release":
            released = True
            continue
        i = min(int(np.searchsorted(t, when)), t.size - 1)
        if released and worst[i] > RECHARGE_MARGIN:
            k = int(np.argmax(deficits(i)))
            out.append(f"brake: {c.kind} at t = {when:g} s before the auxiliary reservoirs "
                       f"recharged: {train.brakes[k].name} is {worst[i] / 1e3:.0f} kPa below "
                       "the charged pipe, so its cylinder pressure is lower")
        released = False
    if released and worst[-1] > RECHARGE_MARGIN:
        k = int(np.argmax(deficits(-1)))
        out.append(f"brake: the brake pipe did not recharge by the end of the run "
                   f"(t = {t[-1]:g} s): {train.brakes[k].name}'s auxiliary reservoir is "
                   f"{worst[-1] / 1e3:.0f} kPa below the charged pipe")
    return out


#: Pa: the drop below its charged value at which a valve's pipe counts as reached by the
#: brake (the issue's 10 kPa; ``pipe_drop_time_s``)
PIPE_DROP = 10e3


def first_brake_time(train, res):
    """When the train's first automatic brake command takes effect (s): ``t_brake`` of the
    single application, else the first service or emergency command's time (or the first
    output time the head passes its position); None if it never does."""
    t = res.t
    commands = getattr(train, "brake_commands", None)
    if not commands:
        return _run_value(res, "t_brake", 0.0)
    for n, c in enumerate(commands, start=1):
        if c.kind not in ("service", "emergency"):
            continue
        if c.position is None:
            return _effect_time(t, None, time=_run_value(res, f"brake_t{n}", c.time))
        return _effect_time(t, res["s_head"],
                            position=_run_value(res, f"brake_x{n}", c.position))
    return None


def _first_crossing(t, y, level, t0):
    """The first time >= t0 at which y(t) reaches level from below (linear between the
    samples), or None."""
    after = t >= t0
    idx = np.flatnonzero(after & (y >= level))
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0 or not after[i - 1]:
        return float(t[i])
    y0, y1 = y[i - 1], y[i]
    return float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1]))


def _pipe_name(brake, res):
    pipe = f"{brake.name}.pipe"
    return pipe if pipe in res else f"{brake.name}.reduction"


def pipe_drop_times(res, names, p0, t0, level=PIPE_DROP):
    """Per pipe quantity of ``names`` (a pressure ``.pipe``, or a ``.reduction`` below
    the charged pipe pressure ``p0``): the first time >= t0 (linear between the samples)
    at which its pipe pressure is ``level`` below its value at the first output time, or
    None.  Evaluated chunk by chunk from t0 on (``Selection.chunks``), until every pipe has
    dropped: a brake application reaches the train's tail within seconds, so a long run
    evaluates a chunk or two of them, not every time (the values of
    :func:`_first_crossing` of each whole row: the same arithmetic)."""
    t = res.t
    out = [None] * len(names)
    i0 = int(np.searchsorted(t, t0, side="left"))  # the first time >= t0
    if not names or i0 >= t.size:
        return out
    pressure = np.array([not n.endswith(".reduction") for n in names])[:, None]

    def pipe(Y):
        return np.where(pressure, Y, p0 - Y)

    start = res.selection(names).chunks(res, 0, 1)  # a selection of its own: in the VM
    first = pipe(next(start)[2])[:, 0]
    start.close()
    pending = np.arange(len(names))
    last = None  # the drops at the time before the chunk's first
    for a, _, Y in res.selection(names).chunks(res, i0):
        D = first[pending, None] - pipe(Y)[pending]
        reached = D >= level
        hit = reached.any(axis=1)
        for j, k in zip(np.flatnonzero(hit), reached[hit].argmax(axis=1)):
            i = a + int(k)
            if i == i0:
                out[pending[j]] = float(t[i])
                continue
            y0 = D[j, k - 1] if k > 0 else last[j]
            y1 = D[j, k]
            out[pending[j]] = float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1]))
        last = D[~hit, -1]
        pending = pending[~hit]
        if not pending.size:
            break
    return out


def brake_timing(train, res, cylinders=None):
    """The brake-timing keys of a run's JSON for either brake model: ``brake_model``;
    ``pipe_drop_time_s``: for each wagon with a valve, head first, the time after the first
    brake command at which its pipe pressure is first PIPE_DROP below its charged value
    (its value at t = 0), None if never (:func:`pipe_drop_times`); ``cylinder_half_time_s``:
    the time after the first brake command at which its cylinder first reaches 50 % of its
    largest pressure in the run, None if it never rises (largest below 1 kPa) or no
    command takes effect.  ``cylinders``: name -> row of the cylinder pressures already
    read (:func:`state_rows`), else they are read here."""
    t = res.t
    t0 = first_brake_time(train, res)
    names = [f"{b.name}.p" for b in train.brakes]
    n = len(names)
    if t0 is None:
        drops, halves = [None] * n, [None] * n
    else:
        p0 = _run_value(res, "pipe_pressure", train.brake_data.pipe_pressure)
        drops = [None if when is None else when - t0 for when in
                 pipe_drop_times(res, [_pipe_name(b, res) for b in train.brakes], p0, t0)]
        if cylinders is None or not all(c in cylinders for c in names):
            cylinders = state_rows(res, names)
        halves = []
        for c in names:
            cyl = cylinders[c]
            top = float(cyl.max())
            when = _first_crossing(t, cyl, 0.5 * top, t0) if top > 1e3 else None
            halves.append(None if when is None else when - t0)
    return {"brake_model": getattr(train, "brake_model", "calibrated"),
            "pipe_drop_time_s": drops, "cylinder_half_time_s": halves}
