//! The iceoryx2 transport of the coupling (iceoryx2 0.10.0, pinned; `interfaces/README.md`).
//!
//! The solver creates every service of `pipesph/<case>/v1/...` (partners only open them) with
//! the quality of service of [`pipesph_interfaces::qos`]:
//!
//! * `control`, request-response `HelloV1` → `WelcomeV1`: the solver is the server;
//! * `inlet/profile` (`[ProfilePointV1]`) and `inlet/bulk` (`BulkStateV1`), header
//!   `MsgHeaderV1`: the solver subscribes; no safe overflow in lock-step and parallel mode, so
//!   a partner that runs more than `DATA_BUFFER_WINDOWS` windows ahead blocks (bounded by its
//!   own send timeout) instead of losing a window; safe overflow with a buffer of one in
//!   free-running mode (the newest wins);
//! * `outlet/profile` and `outlet/bulk`: the solver publishes, with safe overflow (a reader
//!   that falls behind loses old windows, it never blocks the solver);
//! * `status`: each side's `StatusV1` heartbeat, newest wins;
//! * an event service of the same name beside each service (iceoryx2's own `CONNECTED`,
//!   `DISCONNECTED` and `DIED` events configured): the sender notifies `event_id::DATA` after
//!   each sample, which is what the solver's wait blocks on; the solver notifies `ACK` on the
//!   inlet service after it accepted a sample (a Python partner's flow control), `FINAL` after
//!   its last outflow and `ABORT` after an abort message.
//!
//! Every service carries the attributes `pipesph.schema` = "1", `pipesph.units` = "SI",
//! `pipesph.case`, `pipesph.sync_mode` and `pipesph.coord` (the outflow profile's coordinate,
//! `coupling.outflow_coordinate`: "y_over_d" or "r_over_r"); partners require the
//! first two when they open.
//!
//! A dead partner is found by the dead-node scan ([`Node::list`]) that
//! [`Link::partner_alive`] runs: stale nodes are cleaned up, after which the partner's ports
//! are gone from the services' dynamic configuration.

use super::{CouplingError, InflowMessage, Link};
use iceoryx2::node::NodeState;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::service::port_factory::PortFactory as _;
use pipesph_interfaces::{
    attribute, coord_kind, event_id, flag, kind, qos, service_name, sync_mode, BulkStateV1,
    Channel, HelloV1, MsgHeaderV1, ProfilePointV1, StatusV1, WelcomeV1, UNITS,
};
use std::time::{Duration, Instant};

type Ipc = ipc::Service;

/// The solver's end of the shared-memory channel.
pub struct Iox2Link {
    node: Node<Ipc>,
    server: Server<Ipc, HelloV1, (), WelcomeV1, ()>,
    inlet_profile_service: PortFactory<Ipc, [ProfilePointV1], MsgHeaderV1>,
    inlet_bulk_service: PortFactory<Ipc, BulkStateV1, MsgHeaderV1>,
    outlet_profile_service: PortFactory<Ipc, [ProfilePointV1], MsgHeaderV1>,
    inlet_profile: Subscriber<Ipc, [ProfilePointV1], MsgHeaderV1>,
    inlet_bulk: Subscriber<Ipc, BulkStateV1, MsgHeaderV1>,
    inlet_listener: Listener<Ipc>,
    outlet_profile: Publisher<Ipc, [ProfilePointV1], MsgHeaderV1>,
    outlet_bulk: Publisher<Ipc, BulkStateV1, MsgHeaderV1>,
    outlet_notifier: Notifier<Ipc>,
    outlet_bulk_notifier: Notifier<Ipc>,
    inlet_notifier: Notifier<Ipc>,
    inlet_bulk_notifier: Notifier<Ipc>,
    inlet_bulk_listener: Listener<Ipc>,
    status: Publisher<Ipc, StatusV1, MsgHeaderV1>,
    /// The event services of `control` and `status`, which the solver holds no port of: kept
    /// so that they exist for the partners (a service lives while a handle to it does).
    _idle_event_services: [iceoryx2::service::port_factory::event::PortFactory<Ipc>; 2],
    /// Whether the partner publishes bulk states (its Hello's inflow kind): the wait blocks
    /// on the bulk service's events instead of the profile's.
    pub inflow_is_bulk: bool,
    /// Whether the partner is a provider of inflow (its liveness shows on the inlet).
    partner_provides_inflow: bool,
    /// Whether a partner ever connected its inflow publisher (before that, no port is no loss).
    partner_seen: bool,
}

fn transport(what: &str) -> impl FnOnce(String) -> CouplingError + '_ {
    move |e| CouplingError::Transport(format!("{what}: {e}"))
}

fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> CouplingError + '_ {
    move |e| CouplingError::Transport(format!("{what}: {e:?}"))
}

fn name(case: &str, channel: Channel) -> Result<ServiceName, CouplingError> {
    let n = service_name(case, channel).map_err(|e| transport("service name")(e.to_string()))?;
    ServiceName::new(&n).map_err(err("service name"))
}

/// The attributes of every service of `case`.
fn attributes(
    case: &str,
    sync: u16,
    outflow_coord: u16,
) -> Result<AttributeSpecifier, CouplingError> {
    let sync_name = match sync {
        sync_mode::LOCK_STEP => "lock_step",
        sync_mode::PARALLEL => "parallel",
        _ => "free_running",
    };
    let coord_name = match outflow_coord {
        coord_kind::R_OVER_R => "r_over_r",
        coord_kind::YZ_OVER_D => "yz_over_d",
        _ => "y_over_d",
    };
    let mut spec = AttributeSpecifier::new();
    for (key, value) in [
        (attribute::SCHEMA, attribute::SCHEMA_VALUE),
        (attribute::UNITS, UNITS),
        (attribute::CASE, case),
        (attribute::SYNC_MODE, sync_name),
        (attribute::COORD, coord_name),
    ] {
        let k = key.try_into().map_err(err("attribute key"))?;
        let v = value.try_into().map_err(err("attribute value"))?;
        spec = spec.define(&k, &v).map_err(err("attribute"))?;
    }
    Ok(spec)
}

/// The event service beside `channel`, with iceoryx2's connection events.
fn events(
    node: &Node<Ipc>,
    case: &str,
    channel: Channel,
    spec: &AttributeSpecifier,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, CouplingError> {
    node.service_builder(&name(case, channel)?)
        .event()
        .notifier_created_event(EventId::new(event_id::CONNECTED))
        .notifier_dropped_event(EventId::new(event_id::DISCONNECTED))
        .notifier_dead_event(EventId::new(event_id::DIED))
        .create_with_attributes(spec)
        .map_err(|e| {
            CouplingError::Transport(format!(
                "creating the event service of {}: {e:?} (another run of this case?)",
                channel.path()
            ))
        })
}

/// The quality of service of a data service (`interfaces/README.md` section 2.1).
fn data_qos<P: std::fmt::Debug + IceoryxSend + ?Sized>(
    builder: iceoryx2::service::builder::publish_subscribe::Builder<P, MsgHeaderV1, Ipc>,
    buffer: usize,
    safe_overflow: bool,
) -> iceoryx2::service::builder::publish_subscribe::Builder<P, MsgHeaderV1, Ipc> {
    builder
        .history_size(qos::DATA_HISTORY_SIZE)
        .subscriber_max_buffer_size(buffer)
        .enable_safe_overflow(safe_overflow)
        .max_publishers(qos::DATA_MAX_PUBLISHERS)
        .max_subscribers(qos::DATA_MAX_SUBSCRIBERS)
}

/// The solver's iceoryx2 node, after removing what dead nodes of earlier runs left behind (it
/// would otherwise hold the services' port limits).
fn solver_node() -> Result<Node<Ipc>, CouplingError> {
    let node = NodeBuilder::new()
        .name(&NodeName::new("pipesph").map_err(err("node name"))?)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(err("creating the iceoryx2 node"))?;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let _ = view.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
    Ok(node)
}

impl Iox2Link {
    /// Creates every service of `case` for a run with sync mode `sync`, with room for outflow
    /// profiles of `outlet_points` (the partner's publisher sizes the inflow's).
    pub fn create(
        case: &str,
        sync: u16,
        outflow_coord: u16,
        outlet_points: u32,
        partner_provides_inflow: bool,
    ) -> Result<Self, CouplingError> {
        let node = solver_node()?;
        let spec = attributes(case, sync, outflow_coord)?;
        let free_running = sync == sync_mode::FREE_RUNNING;
        let (buffer, safe_overflow) = if free_running {
            (qos::FREE_RUNNING_BUFFER, true)
        } else {
            (qos::DATA_BUFFER_WINDOWS, false)
        };
        let inlet_profile_service = data_qos(
            node.service_builder(&name(case, Channel::InletProfile)?)
                .publish_subscribe::<[ProfilePointV1]>()
                .user_header::<MsgHeaderV1>(),
            buffer,
            safe_overflow,
        )
        .create_with_attributes(&spec)
        .map_err(err("inlet/profile service"))?;
        let inlet_profile = inlet_profile_service
            .subscriber_builder()
            .create()
            .map_err(err("inlet/profile subscriber"))?;
        let inlet_bulk_service = data_qos(
            node.service_builder(&name(case, Channel::InletBulk)?)
                .publish_subscribe::<BulkStateV1>()
                .user_header::<MsgHeaderV1>(),
            buffer,
            safe_overflow,
        )
        .create_with_attributes(&spec)
        .map_err(err("inlet/bulk service"))?;
        let inlet_bulk = inlet_bulk_service
            .subscriber_builder()
            .create()
            .map_err(err("inlet/bulk subscriber"))?;
        // The inlet event services: the partner's DATA wakes the solver, the solver's ACK the
        // partner.
        let inlet_event = events(&node, case, Channel::InletProfile, &spec)?;
        let inlet_listener = inlet_event
            .listener_builder()
            .create()
            .map_err(err("inlet/profile listener"))?;
        let inlet_notifier = inlet_event
            .notifier_builder()
            .create()
            .map_err(err("inlet/profile notifier"))?;
        let inlet_bulk_event = events(&node, case, Channel::InletBulk, &spec)?;
        let inlet_bulk_listener = inlet_bulk_event
            .listener_builder()
            .create()
            .map_err(err("inlet/bulk listener"))?;
        let inlet_bulk_notifier = inlet_bulk_event
            .notifier_builder()
            .create()
            .map_err(err("inlet/bulk notifier"))?;
        let outlet_profile_service = data_qos(
            node.service_builder(&name(case, Channel::OutletProfile)?)
                .publish_subscribe::<[ProfilePointV1]>()
                .user_header::<MsgHeaderV1>(),
            qos::DATA_BUFFER_WINDOWS,
            true,
        )
        .create_with_attributes(&spec)
        .map_err(err("outlet/profile service"))?;
        let outlet_profile = outlet_profile_service
            .publisher_builder()
            .initial_max_slice_len(outlet_points.max(1) as usize)
            .create()
            .map_err(err("outlet/profile publisher"))?;
        let outlet_bulk_service = data_qos(
            node.service_builder(&name(case, Channel::OutletBulk)?)
                .publish_subscribe::<BulkStateV1>()
                .user_header::<MsgHeaderV1>(),
            qos::DATA_BUFFER_WINDOWS,
            true,
        )
        .create_with_attributes(&spec)
        .map_err(err("outlet/bulk service"))?;
        let outlet_bulk = outlet_bulk_service
            .publisher_builder()
            .create()
            .map_err(err("outlet/bulk publisher"))?;
        let outlet_notifier = events(&node, case, Channel::OutletProfile, &spec)?
            .notifier_builder()
            .create()
            .map_err(err("outlet/profile notifier"))?;
        let outlet_bulk_notifier = events(&node, case, Channel::OutletBulk, &spec)?
            .notifier_builder()
            .create()
            .map_err(err("outlet/bulk notifier"))?;
        let status_events = events(&node, case, Channel::Status, &spec)?;
        let status_service = node
            .service_builder(&name(case, Channel::Status)?)
            .publish_subscribe::<StatusV1>()
            .user_header::<MsgHeaderV1>()
            .history_size(qos::STATUS_HISTORY_SIZE)
            .subscriber_max_buffer_size(qos::STATUS_BUFFER)
            .enable_safe_overflow(true)
            .max_publishers(qos::STATUS_MAX_PUBLISHERS)
            .max_subscribers(qos::STATUS_MAX_SUBSCRIBERS)
            .create_with_attributes(&spec)
            .map_err(err("status service"))?;
        let status = status_service
            .publisher_builder()
            .create()
            .map_err(err("status publisher"))?;
        // The control service last: a partner that can open it finds every other service.
        let control = node
            .service_builder(&name(case, Channel::Control)?)
            .request_response::<HelloV1, WelcomeV1>()
            .max_servers(qos::CONTROL_MAX_SERVERS)
            .max_clients(qos::CONTROL_MAX_CLIENTS)
            .create_with_attributes(&spec)
            .map_err(err("control service"))?;
        let server = control
            .server_builder()
            .create()
            .map_err(err("control server"))?;
        let control_events = events(&node, case, Channel::Control, &spec)?;
        Ok(Self {
            node,
            server,
            inlet_profile_service,
            inlet_bulk_service,
            outlet_profile_service,
            inlet_profile,
            inlet_bulk,
            inlet_listener,
            outlet_profile,
            outlet_bulk,
            outlet_notifier,
            outlet_bulk_notifier,
            inlet_notifier,
            inlet_bulk_notifier,
            inlet_bulk_listener,
            status,
            _idle_event_services: [control_events, status_events],
            inflow_is_bulk: false,
            partner_provides_inflow,
            partner_seen: false,
        })
    }

    /// The next inflow sample already in a queue, profile first.
    fn try_receive(&mut self) -> Result<Option<InflowMessage>, CouplingError> {
        if let Some(s) = self
            .inlet_profile
            .receive()
            .map_err(err("receiving inlet/profile"))?
        {
            self.partner_seen = true;
            return Ok(Some(InflowMessage {
                header: *s.user_header(),
                points: s.payload().to_vec(),
                bulk: None,
            }));
        }
        if let Some(s) = self
            .inlet_bulk
            .receive()
            .map_err(err("receiving inlet/bulk"))?
        {
            self.partner_seen = true;
            return Ok(Some(InflowMessage {
                header: *s.user_header(),
                points: Vec::new(),
                bulk: Some(*s.payload()),
            }));
        }
        Ok(None)
    }
}

impl Link for Iox2Link {
    fn handshake(
        &mut self,
        timeout: Duration,
        answer: &mut dyn FnMut(&HelloV1) -> WelcomeV1,
    ) -> Result<Option<(HelloV1, WelcomeV1)>, CouplingError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(request) = self.server.receive().map_err(err("receiving a hello"))? {
                let hello = *request.payload();
                let welcome = answer(&hello);
                request
                    .send_copy(welcome)
                    .map_err(err("answering the hello"))?;
                return Ok(Some((hello, welcome)));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            // The control service has no event: poll (the handshake happens once).
            if self.node.wait(Duration::from_millis(2)).is_err() {
                return Ok(None);
            }
        }
    }

    fn next_inflow(&mut self, timeout: Duration) -> Result<Option<InflowMessage>, CouplingError> {
        if let Some(m) = self.try_receive()? {
            return Ok(Some(m));
        }
        if timeout.is_zero() {
            return Ok(None);
        }
        // Block on the DATA event (or any other), then look again; a notification may have
        // been consumed by an earlier wait, so a short timeout re-checks the queues.
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            let listener = if self.inflow_is_bulk {
                &self.inlet_bulk_listener
            } else {
                &self.inlet_listener
            };
            listener
                .timed_wait(|_| {}, left.min(Duration::from_millis(50)))
                .map_err(err("waiting for inflow"))?;
            if let Some(m) = self.try_receive()? {
                return Ok(Some(m));
            }
        }
    }

    fn publish_outflow(
        &mut self,
        header: &MsgHeaderV1,
        points: &[ProfilePointV1],
        bulk: &BulkStateV1,
    ) -> Result<(), CouplingError> {
        let mut sample = self
            .outlet_profile
            .loan_slice_uninit(points.len())
            .map_err(err("loaning an outlet/profile sample"))?;
        *sample.user_header_mut() = *header;
        let sample = sample.write_from_fn(|i| points[i]);
        sample.send().map_err(err("sending outlet/profile"))?;
        let mut bulk_header = *header;
        bulk_header.kind = pipesph_interfaces::kind::BULK;
        bulk_header.n_points = 0;
        let mut sample = self
            .outlet_bulk
            .loan_uninit()
            .map_err(err("loaning an outlet/bulk sample"))?;
        *sample.user_header_mut() = bulk_header;
        sample
            .write_payload(*bulk)
            .send()
            .map_err(err("sending outlet/bulk"))?;
        let id = EventId::new(if header.has(flag::FINAL) {
            event_id::FINAL
        } else if header.has(flag::ABORT) {
            event_id::ABORT
        } else {
            event_id::DATA
        });
        for n in [&self.outlet_notifier, &self.outlet_bulk_notifier] {
            n.notify_with_custom_event_id(id)
                .map_err(err("notifying the outflow"))?;
        }
        Ok(())
    }

    fn acknowledge(&mut self, message_kind: u16) -> Result<(), CouplingError> {
        let n = if message_kind == kind::BULK {
            &self.inlet_bulk_notifier
        } else {
            &self.inlet_notifier
        };
        n.notify_with_custom_event_id(EventId::new(event_id::ACK))
            .map_err(err("acknowledging the inflow"))?;
        Ok(())
    }

    fn set_bulk_inflow(&mut self, bulk: bool) {
        self.inflow_is_bulk = bulk;
    }

    fn publish_status(
        &mut self,
        header: &MsgHeaderV1,
        status: &StatusV1,
    ) -> Result<(), CouplingError> {
        let mut sample = self
            .status
            .loan_uninit()
            .map_err(err("loaning a status sample"))?;
        *sample.user_header_mut() = *header;
        sample
            .write_payload(*status)
            .send()
            .map_err(err("sending the status"))?;
        Ok(())
    }

    fn partner_alive(&mut self) -> bool {
        let mut found_dead = false;
        let _ = Node::<Ipc>::list(self.node.config(), |state| {
            if let NodeState::Dead(view) = state {
                found_dead = true;
                let _ = view.try_remove_stale_resources();
            }
            CallbackProgression::Continue
        });
        let publishers = self
            .inlet_profile_service
            .dynamic_config()
            .number_of_publishers()
            + self
                .inlet_bulk_service
                .dynamic_config()
                .number_of_publishers();
        let subscribers = self
            .outlet_profile_service
            .dynamic_config()
            .number_of_subscribers();
        let ports = if self.partner_provides_inflow {
            publishers
        } else {
            subscribers
        };
        if ports > 0 {
            self.partner_seen = true;
        }
        // A clean exit drops the ports too; before the first message, no port is no loss.
        ports > 0 || !(self.partner_seen || found_dead)
    }
}
