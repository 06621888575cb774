//! The partner's end of the channel, for a Rust partner that provides the inflow: opens the
//! solver's services, says Hello, publishes inflow profiles and reads the outflow.
//!
//! The solver creates every service (the control service last); [`Partner::connect`] retries
//! opening them until its timeout, so either process may start first. After an accepted
//! Hello, the partner publishes on `inlet/profile` (notifying [`event_id::DATA`] on its event
//! service after each sample, which is what the solver's wait blocks on) and reads
//! `outlet/profile`, waking on the solver's notifications there.
//!
//! ```no_run
//! use pipesph_interfaces::partner::Partner;
//! use pipesph_interfaces::{HelloV1, MsgHeaderV1, kind};
//! use std::time::Duration;
//! # fn hello() -> HelloV1 { HelloV1::ZEROED }
//! # fn points() -> Vec<pipesph_interfaces::ProfilePointV1> { Vec::new() }
//! let partner = Partner::connect("my_case", "upstream", &hello(), 64, Duration::from_secs(60))?;
//! let w = *partner.welcome();
//! let mut header = MsgHeaderV1::new(kind::PROFILE, 0, w.t_start_s, w.t_start_s + w.window_dt_s);
//! header.n_points = points().len() as u32;
//! partner.send_profile(&header, &points())?;
//! if let Some((h, outflow)) = partner.receive_outflow(Duration::from_secs(10))? {
//!     println!("window {}: {} points", h.window, outflow.len());
//! }
//! # Ok::<(), pipesph_interfaces::partner::PartnerError>(())
//! ```

use crate::text::read_text;
use crate::{event_id, service_name, Channel, HelloV1, MsgHeaderV1, ProfilePointV1, WelcomeV1};
use core::time::Duration;
use iceoryx2::port::client::Client;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::Instant;

type Ipc = ipc::Service;

/// How often [`Partner::connect`] retries opening the services, and how long a wait for the
/// outflow blocks on the event before it looks at the queue again (a notification can be
/// consumed by an earlier wait).
const POLL: Duration = Duration::from_millis(10);

/// What went wrong on the partner's side, with the operation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PartnerError(pub String);

impl core::fmt::Display for PartnerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl core::error::Error for PartnerError {}

fn fail<E: core::fmt::Debug>(what: &str) -> impl FnOnce(E) -> PartnerError + '_ {
    move |e| PartnerError(format!("{what}: {e:?}"))
}

/// A connected, accepted inflow provider.
pub struct Partner {
    _node: Node<Ipc>,
    _client: Client<Ipc, HelloV1, (), WelcomeV1, ()>,
    welcome: WelcomeV1,
    inlet: Publisher<Ipc, [ProfilePointV1], MsgHeaderV1>,
    inlet_notifier: Notifier<Ipc>,
    outlet: Subscriber<Ipc, [ProfilePointV1], MsgHeaderV1>,
    outlet_listener: Listener<Ipc>,
}

impl Partner {
    /// Opens the services of `case` as node `node_name`, sends `hello` and waits for the
    /// Welcome, all within `timeout`. `max_points` is the most points one profile will hold.
    /// A rejected Hello is an error carrying the solver's reason.
    pub fn connect(
        case: &str,
        node_name: &str,
        hello: &HelloV1,
        max_points: usize,
        timeout: Duration,
    ) -> Result<Self, PartnerError> {
        let deadline = Instant::now() + timeout;
        let node = NodeBuilder::new()
            .name(&NodeName::new(node_name).map_err(fail("node name"))?)
            .create::<Ipc>()
            .map_err(fail("creating the node"))?;
        let name = |channel| -> Result<ServiceName, PartnerError> {
            let text = service_name(case, channel).map_err(|e| PartnerError(e.to_string()))?;
            ServiceName::new(&text).map_err(fail("service name"))
        };
        // The control service is created last: once it opens, every other service exists.
        let control = loop {
            match node
                .service_builder(&name(Channel::Control)?)
                .request_response::<HelloV1, WelcomeV1>()
                .open()
            {
                Ok(s) => break s,
                Err(_) if Instant::now() < deadline => std::thread::sleep(POLL),
                Err(e) => return Err(PartnerError(format!("no solver on {case}: {e:?}"))),
            }
        };
        let inlet_service = node
            .service_builder(&name(Channel::InletProfile)?)
            .publish_subscribe::<[ProfilePointV1]>()
            .user_header::<MsgHeaderV1>()
            .open()
            .map_err(fail("opening inlet/profile"))?;
        let inlet = inlet_service
            .publisher_builder()
            .initial_max_slice_len(max_points.max(1))
            .create()
            .map_err(fail("creating the inlet publisher"))?;
        let inlet_notifier = node
            .service_builder(&name(Channel::InletProfile)?)
            .event()
            .open()
            .map_err(fail("opening the inlet/profile events"))?
            .notifier_builder()
            .create()
            .map_err(fail("creating the inlet notifier"))?;
        let outlet = node
            .service_builder(&name(Channel::OutletProfile)?)
            .publish_subscribe::<[ProfilePointV1]>()
            .user_header::<MsgHeaderV1>()
            .open()
            .map_err(fail("opening outlet/profile"))?
            .subscriber_builder()
            .create()
            .map_err(fail("creating the outlet subscriber"))?;
        let outlet_listener = node
            .service_builder(&name(Channel::OutletProfile)?)
            .event()
            .open()
            .map_err(fail("opening the outlet/profile events"))?
            .listener_builder()
            .create()
            .map_err(fail("creating the outlet listener"))?;

        let client = control
            .client_builder()
            .create()
            .map_err(fail("creating the control client"))?;
        let pending = client
            .send_copy(*hello)
            .map_err(fail("sending the Hello"))?;
        let welcome = loop {
            if let Some(r) = pending.receive().map_err(fail("receiving the Welcome"))? {
                break *r.payload();
            }
            if Instant::now() > deadline {
                return Err(PartnerError("no Welcome from the solver".into()));
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        if welcome.accepted != 1 {
            return Err(PartnerError(format!(
                "Hello rejected (reason {}): {}",
                welcome.reason,
                read_text(&welcome.message).unwrap_or("?")
            )));
        }
        Ok(Self {
            _node: node,
            _client: client,
            welcome,
            inlet,
            inlet_notifier,
            outlet,
            outlet_listener,
        })
    }

    /// The solver's Welcome: the agreed window, times and limits.
    pub fn welcome(&self) -> &WelcomeV1 {
        &self.welcome
    }

    /// Publishes one inflow profile and notifies the solver. The header is sent as given
    /// (set its `n_points`, flags and window).
    pub fn send_profile(
        &self,
        header: &MsgHeaderV1,
        points: &[ProfilePointV1],
    ) -> Result<(), PartnerError> {
        let mut sample = self
            .inlet
            .loan_slice_uninit(points.len())
            .map_err(fail("loaning an inlet sample"))?;
        *sample.user_header_mut() = *header;
        sample
            .write_from_fn(|i| points[i])
            .send()
            .map_err(fail("sending the inflow"))?;
        self.inlet_notifier
            .notify_with_custom_event_id(EventId::new(event_id::DATA))
            .map_err(fail("notifying the solver"))?;
        Ok(())
    }

    /// The next outflow profile the solver published (INITIAL, every window, FINAL or ABORT:
    /// see the header's flags), waiting up to `timeout`; `Ok(None)` if none came.
    pub fn receive_outflow(
        &self,
        timeout: Duration,
    ) -> Result<Option<(MsgHeaderV1, Vec<ProfilePointV1>)>, PartnerError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self
                .outlet
                .receive()
                .map_err(fail("receiving the outflow"))?
            {
                return Ok(Some((*s.user_header(), s.payload().to_vec())));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.outlet_listener
                .timed_wait(|_| {}, left.min(POLL))
                .map_err(fail("waiting for the outflow"))?;
        }
    }
}
