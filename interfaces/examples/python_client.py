#!/usr/bin/env python3
"""A Python coupling partner of `pipesph run` (lock-step, the partner leads).

It prescribes the inflow profile every window (a uniform velocity that steps from U0 to U1 at
--step-s; the first phase across the whole section) and reads the solver's outflow profile and
bulk state of each window, printing one line per window:

    window K t_end T: inflow U u | outflow N points, mean u M, p_mean P, mass flow F

Uses the `iceoryx2` package from PyPI (pinned: iceoryx2==0.10.0) and the bindings in
interfaces/python/pipesph_coupling_v1.py. Start it beside the solver, in either order:

    pipesph run cases/coupled/channel_slug.toml
    python3 interfaces/examples/python_client.py --case channel_slug \\
        --phase water:1000 --phase oil:800 --window-s 0.05 --end-s 4 --diameter-m 0.01

Exit status 0 when the solver's FINAL outflow arrived, 1 on any failure.
"""

import argparse
import ctypes
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))

import iceoryx2 as iox2  # noqa: E402
import numpy as np  # noqa: E402
import pipesph_coupling_v1 as pc  # noqa: E402


def parse():
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--case", required=True, help="the case's coupling.service (default: its name)")
    a.add_argument("--phase", action="append", required=True, help="NAME:DENSITY, in case order")
    a.add_argument("--window-s", type=float, required=True)
    a.add_argument("--end-s", type=float, required=True)
    a.add_argument("--diameter-m", type=float, required=True)
    a.add_argument("--points", type=int, default=11)
    a.add_argument("--u0-m-s", type=float, default=0.01)
    a.add_argument("--u1-m-s", type=float, default=0.015)
    a.add_argument("--step-s", type=float, default=0.1)
    a.add_argument("--timeout-s", type=float, default=60.0)
    return a.parse_args()


def retry(what, deadline, make):
    """The solver creates the services: retry opening until they exist."""
    while True:
        try:
            return make()
        except Exception as e:  # iceoryx2 raises its own exception types
            if time.monotonic() > deadline:
                raise SystemExit(f"python_client: {what}: {e}")
            time.sleep(0.02)


def main():
    o = parse()
    phases = [(p.split(":")[0], float(p.split(":")[1])) for p in o.phase]
    deadline = time.monotonic() + o.timeout_s
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    need = (iox2.AttributeVerifier.new()
            .require(iox2.AttributeKey.new(pc.ATTR_SCHEMA), iox2.AttributeValue.new(pc.ATTR_SCHEMA_VALUE))
            .require(iox2.AttributeKey.new(pc.ATTR_UNITS), iox2.AttributeValue.new(pc.UNITS)))

    def name(channel):
        return iox2.ServiceName.new(pc.service_name(o.case, channel))

    # The control service is created last: once it opens, every other service exists.
    control = retry("no solver", deadline, lambda: node.service_builder(name(pc.CHANNEL_CONTROL))
                    .request_response(pc.HelloV1, pc.WelcomeV1).open_with_attributes(need))
    inlet = (node.service_builder(name(pc.CHANNEL_INLET_PROFILE))
             .publish_subscribe(iox2.Slice[pc.ProfilePointV1]).user_header(pc.MsgHeaderV1)
             .open_with_attributes(need))
    inlet_events = node.service_builder(name(pc.CHANNEL_INLET_PROFILE)).event().open()
    notifier = inlet_events.notifier_builder().create()
    acks = inlet_events.listener_builder().create()
    publisher = (inlet.publisher_builder().initial_max_slice_len(o.points)
                 .backpressure_strategy(iox2.BackpressureStrategy.DiscardData).create())
    outlet = (node.service_builder(name(pc.CHANNEL_OUTLET_PROFILE))
              .publish_subscribe(iox2.Slice[pc.ProfilePointV1]).user_header(pc.MsgHeaderV1)
              .open_with_attributes(need))
    outlet_sub = outlet.subscriber_builder().create()
    outlet_bulk = (node.service_builder(name(pc.CHANNEL_OUTLET_BULK))
                   .publish_subscribe(pc.BulkStateV1).user_header(pc.MsgHeaderV1)
                   .open_with_attributes(need))
    bulk_sub = outlet_bulk.subscriber_builder().create()

    hello = pc.HelloV1(schema_major=pc.SCHEMA_MAJOR, schema_minor=pc.SCHEMA_MINOR,
                       role=pc.ROLE_INLET_PROVIDER, sync_mode=pc.SYNC_MODE_LOCK_STEP,
                       units=pc.UNITS_SI, coord_kind=pc.COORD_KIND_Y_OVER_D,
                       n_phases=len(phases), inflow_kind=pc.INFLOW_KIND_PROFILE,
                       max_points=o.points, window_dt_s=o.window_s, t_start_s=0.0,
                       t_end_s=o.end_s, pipe_diameter_m=o.diameter_m)
    for k, (phase, rho) in enumerate(phases):
        hello.phase_density_kg_m3[k] = rho
        pc.set_text(hello, "phase_names", phase, k)
    pc.set_text(hello, "participant", "python_client")
    pending = control.client_builder().create().send_copy(hello)
    while (response := pending.receive()) is None:
        if time.monotonic() > deadline:
            raise SystemExit("python_client: no Welcome")
        time.sleep(0.005)
    welcome = response.payload().contents
    if not welcome.accepted:
        raise SystemExit(f"python_client: rejected ({welcome.reason}): {pc.get_text(welcome, 'message')}")
    print(f"python_client: accepted, window {welcome.window_dt_s} s", file=sys.stderr)

    windows = int(np.ceil((welcome.t_end_s - welcome.t_start_s) / welcome.window_dt_s - 1e-6))

    def t(k):
        return min(welcome.t_start_s + k * welcome.window_dt_s, welcome.t_end_s)

    def velocity(time_s):
        return o.u0_m_s if time_s < o.step_s else o.u1_m_s

    def publish(window, flags, t0, t1):
        sample = publisher.loan_slice_uninit(o.points)
        h = sample.user_header().contents
        h.schema_major, h.schema_minor, h.kind, h.flags = pc.SCHEMA_MAJOR, pc.SCHEMA_MINOR, pc.KIND_PROFILE, flags
        h.window, h.n_points, h.t_begin_s, h.t_end_s = window, o.points, t0, t1
        points = pc.loaned_points_array(sample, o.points)  # count=n: iceoryx2 bug #1533
        points[:] = 0
        points["coord"][:, 0] = np.linspace(-0.5, 0.5, o.points)
        points["vel_m_s"][:, 0] = velocity(t1)
        points["phase_fraction"][:, 0] = 1.0
        del points
        sample.assume_init().send()
        notifier.notify_with_custom_event_id(iox2.EventId.new(pc.EVENT_ID_DATA))

    def wait_for_ack():
        """ACK flow control: the solver acknowledges every accepted message."""
        stop = time.monotonic() + welcome.send_timeout_s + welcome.window_timeout_s
        while time.monotonic() < stop:
            for event in acks.timed_wait(iox2.Duration.from_millis(100)):
                if event.id.as_value == pc.EVENT_ID_ACK:
                    return
        raise SystemExit("python_client: no ACK: solver lost")

    def outflow(k):
        """The solver's outflow profile and bulk state of window k (not its INITIAL one)."""
        profile = bulk = None
        stop = time.monotonic() + welcome.window_timeout_s
        while time.monotonic() < stop and (profile is None or bulk is None):
            s = outlet_sub.receive()
            if s is not None:
                h = s.user_header().contents
                if h.flags & pc.FLAG_ABORT:
                    raise SystemExit("python_client: the solver aborted")
                if h.window == k and not h.flags & pc.FLAG_INITIAL:
                    profile = (h.t_end_s, h.flags, pc.received_points_array(s).copy())
            b = bulk_sub.receive()
            if b is not None:
                h = b.user_header().contents
                if h.window == k and not h.flags & pc.FLAG_INITIAL:
                    bulk = pc.BulkStateV1.from_buffer_copy(b.payload().contents)
            if s is None and b is None:
                time.sleep(0.0005)
        if profile is None or bulk is None:
            raise SystemExit(f"python_client: no outflow for window {k}")
        return profile, bulk

    # A restarted solver resumes at first_window (0 for a new run): start there.
    first = welcome.first_window
    publish(first, pc.FLAG_INITIAL, t(first), t(first))
    wait_for_ack()
    for k in range(first, windows):
        publish(k, pc.FLAG_FINAL if k == windows - 1 else 0, t(k), t(k + 1))
        wait_for_ack()
        (t_end, flags, points), bulk = outflow(k)
        mass_flow = sum(bulk.mass_flow_kg_s[i] for i in range(len(phases)))
        print(f"window {k} t_end {t_end:.4f}: inflow U {velocity(t(k + 1)):.5f} | outflow "
              f"{len(points)} points, mean u {points['vel_m_s'][:, 0].mean():.5f}, "
              f"p_mean {bulk.p_mean_gauge_pa:.4f}, mass flow {mass_flow:.6f}", flush=True)
        if flags & pc.FLAG_FINAL:
            print("python_client: the solver finished", file=sys.stderr)
            return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
