//! The bridge's loop: one thread that polls the local subscribers and the Zenoh
//! subscribers, keeps the proxy of the remote peer up exactly while the remote peer is alive,
//! and declares its own side's liveliness token.
//!
//! Liveness, end to end:
//! - the plant's bridge declares `acchil/<instance>/alive/plant` while a live `plant` node
//!   runs on its host;
//! - the controller's bridge keeps its proxy (node `plant` and the plant's streams) up while
//!   that token is seen, and declares `acchil/<instance>/alive/controller` while a live
//!   `controller` node runs on its host *and* its proxy is up (so the plant's samples have a
//!   publisher on the controller's host before the plant can start);
//! - the plant's bridge keeps its proxy (node `controller` and the controller's streams) up
//!   while that token is seen. The plant starts once the proxy's actuator publisher is there;
//!   when the token goes (the controller died, its bridge died, or the link was lost for a
//!   lease) the proxy node goes, and the plant's next liveness check finds no `controller`
//!   node: `PEER_DEAD`, its miss policy; the token back is a new proxy and the first answer
//!   a `PEER_JOINED`.

use crate::routes::{Carried, Inward, Outward, ROUTES, Route, decode};
use crate::timing::{self, Inbound, Outbound, SeqRing, Turnaround};
use crate::{BridgeError, BridgeSettings, NODE_BRIDGE, Side, alive_key, key_expr, zerr};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use wire_contract::clock::{monotonic_ns, thread_cpu_ns};
use wire_contract::ports::{self, Ipc, PeerStatus};
use wire_contract::{
    ActuatorSample, Answer, BridgeTiming, Event, EventKind, SENSOR_FLAG_END_OF_RUN, SensorSample, Stream,
};
use zenoh::Wait;
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher as ZPublisher, Subscriber as ZSubscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, Sample, SampleKind};

/// How often the local peer's node is looked up (a node listing allocates: off the sample path).
const LOCAL_CHECK: Duration = Duration::from_millis(20);
/// The controller's bridge keeps the plant's proxy this long after the plant's token went, so
/// that the plant's last samples (`END_OF_RUN`), which may arrive after the token's
/// withdrawal, still reach the controller and are read there. With 200 ms, controller-rt once
/// ended without the run's end on a loaded machine (its plant gone, not the END_OF_RUN
/// sample; the cause was not traced further).
const CONTROLLER_SIDE_LINGER: Duration = Duration::from_secs(1);
/// Queue of a Zenoh subscriber (samples from the network not yet republished).
const INWARD_QUEUE: usize = 4096;

/// How long a stopping bridge goes on carrying what is still queued, and then how long the
/// plant's end waits for the remote controller to be done (both within the launcher's
/// 3 s grace for the bridge).
const STOP_DRAIN_LIMIT: Duration = Duration::from_secs(1);

/// A sample from the network and when it arrived (CLOCK_MONOTONIC, ns; stamped in Zenoh's
/// callback, so the bridge's own queueing after it is measured).
type Arrived = (u64, Sample);

/// What one stream carried.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StreamCount {
    /// The stream's name.
    pub stream: &'static str,
    /// Local samples put on the network.
    pub out: u64,
    /// Samples from the network republished locally.
    pub delivered: u64,
    /// Samples from the network dropped because the remote peer was not (or no longer) alive.
    pub dropped: u64,
    /// Samples from the network refused (wrong size: another contract version or layout).
    pub refused: u64,
    /// Notifications sent after delivered samples (event services).
    pub notified: u64,
}

/// What a bridge did, printed when it ends.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BridgeReport {
    /// Per stream.
    pub streams: Vec<StreamCount>,
    /// Times the proxy of the remote peer came up.
    pub proxy_ups: u64,
    /// Times it went down.
    pub proxy_downs: u64,
    /// Failed local receives, publishes or network puts.
    pub errors: u64,
    /// The plant's end: `bridge_timing` samples published (one per step answered).
    pub timing_published: u64,
    /// The plant's end: of those, steps whose answer came without the controller's end's
    /// turnaround (no attachment: a foreign Zenoh controller; or a refused one).
    pub timing_without_turnaround: u64,
    /// The plant's end: attachments refused (wrong size or format, another step, a
    /// turnaround longer than the round trip); counted and ignored.
    pub malformed_attachments: u64,
    /// The plant's end: answers to a step it did not carry out (or answered before): no timing.
    pub unmatched_answers: u64,
    /// The controller's end: answers sent with their turnaround attached.
    pub turnarounds_sent: u64,
    /// Network peers Zenoh refused a session (a second controller, a certificate of
    /// another authority), each reported as `PEER_REFUSED` (the first 64 between two
    /// passes of the loop; the rest only counted).
    pub peers_refused: u64,
}

impl std::fmt::Display for BridgeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "proxy up {} times, down {} times", self.proxy_ups, self.proxy_downs)?;
        for s in &self.streams {
            write!(f, "; {}: out {} in {}", s.stream, s.out, s.delivered)?;
            if s.notified > 0 {
                write!(f, " notified {}", s.notified)?;
            }
            if s.dropped > 0 {
                write!(f, " dropped {}", s.dropped)?;
            }
            if s.refused > 0 {
                write!(f, " refused {}", s.refused)?;
            }
        }
        if self.timing_published + self.unmatched_answers + self.malformed_attachments > 0 {
            write!(
                f,
                "; bridge timing: published {} (without turnaround {}), malformed attachments {}, unmatched answers {}",
                self.timing_published,
                self.timing_without_turnaround,
                self.malformed_attachments,
                self.unmatched_answers
            )?;
        }
        if self.turnarounds_sent > 0 {
            write!(f, "; turnarounds sent {}", self.turnarounds_sent)?;
        }
        if self.peers_refused > 0 {
            write!(f, "; peers refused {}", self.peers_refused)?;
        }
        write!(f, "; errors {}", self.errors)
    }
}

struct OutSlot {
    route: &'static Route,
    sub: Box<dyn Outward>,
    publisher: ZPublisher<'static>,
}

struct InSlot {
    route: &'static Route,
    sub: ZSubscriber<mpsc::Receiver<Arrived>>,
    /// The event service notified after each delivered sample.
    notifies: Option<Stream>,
    /// The last sample of a stream with history (`controller_info`), kept for a proxy that
    /// comes up later.
    last: Option<Vec<u8>>,
}

/// The remote peer on this host: a node named after its role and its publishers.
struct Proxy {
    inward: Vec<Option<Box<dyn Inward>>>,
    notifiers: Vec<(Stream, Notifier<Ipc>)>,
    // Dropped last: the ports first.
    _node: Node<Ipc>,
}

struct Bridge<'a> {
    s: &'a BridgeSettings,
    _node: Node<Ipc>,
    iox_config: iceoryx2::config::Config,
    session: zenoh::Session,
    outs: Vec<OutSlot>,
    ins: Vec<InSlot>,
    counts: Vec<StreamCount>,
    remote_alive: ZSubscriber<FifoChannelHandler<Sample>>,
    remote_seen: bool,
    remote_gone_at: Option<Instant>,
    proxy: Option<Proxy>,
    own: Vec<UniquePublisherId>,
    refusals: Publisher<Ipc, Event, ()>,
    token: Option<LivelinessToken>,
    local_alive: bool,
    next_local_check: Instant,
    /// Samples held by an injected delay: (slot, arrival), the arrival stamped with the time
    /// the delay is over (CLOCK_MONOTONIC, ns).
    delayed: VecDeque<(usize, Arrived)>,
    report: BridgeReport,
    /// The plant's end: its publisher of `bridge_timing`.
    timing_pub: Option<Publisher<Ipc, BridgeTiming, ()>>,
    /// The plant's end: the sensor samples it put into Zenoh, by sequence.
    sent: SeqRing<Outbound>,
    /// The controller's end: arrival, its work and its CPU time on each sensor sample it
    /// republished.
    arrivals: SeqRing<(u64, u64, u64)>,
}

fn log(s: &BridgeSettings, what: &str) {
    eprintln!("bridge ({} side, {}): {what}", s.side.name(), s.instance);
}

/// Runs a bridge until `stop` is set. Errors at start (a config Zenoh refuses, a service of
/// another contract) end it; a lost link does not (Zenoh reconnects to the `connect`
/// endpoints, and the peers see the remote side dead and back).
pub fn run(s: &BridgeSettings, stop: &AtomicBool) -> Result<BridgeReport, BridgeError> {
    let mut b = Bridge::open(s)?;
    log(
        s,
        &format!(
            "up (zenoh id {}; listen {:?}, connect {:?}{}{})",
            b.session.zid(),
            s.listen,
            s.connect,
            if s.tls.is_some() { ", mutual TLS" } else { "" },
            if s.delay.is_zero() {
                String::new()
            } else {
                format!(", injected delay {} s", s.delay.as_secs_f64())
            }
        ),
    );
    while !stop.load(Ordering::Relaxed) {
        let busy = b.step()?;
        if !busy {
            std::thread::sleep(s.poll_interval);
        }
    }
    // What the local peers published before the stop still goes out: the launcher stops the
    // plant's bridge right after plant-rt ended, and a bridge that lags behind (a loaded
    // machine) still holds the plant's last samples, END_OF_RUN among them. Without this,
    // at load average 4 the remote controller never got END_OF_RUN and ended as if its
    // plant had vanished.
    // Samples still held by an injected delay are waited for too.
    let until = Instant::now() + STOP_DRAIN_LIMIT;
    while Instant::now() < until {
        if !b.step()? {
            if b.delayed.is_empty() {
                break;
            }
            std::thread::sleep(s.poll_interval);
        }
    }
    // Zenoh sends what was put in the background, and closing the session drops what it
    // still queues: at load average 2, 235 of the plant's last samples (END_OF_RUN among
    // them) were put here and never reached the controller's host. The remote controller's
    // token goes once it has read the run's end (or given its plant up), so the plant's end
    // keeps its session until then, within the limit.
    if s.side == Side::Plant {
        let until = Instant::now() + STOP_DRAIN_LIMIT;
        while b.remote_seen && Instant::now() < until {
            if !b.step()? {
                std::thread::sleep(s.poll_interval);
            }
        }
    }
    b.proxy_down("bridge stopping");
    b.token = None;
    b.report.streams = b.counts.clone();
    let report = b.report.clone();
    if let Err(e) = b.session.close().wait() {
        log(s, &format!("closing the zenoh session: {e}"));
    }
    log(s, &format!("stopped: {report}"));
    Ok(report)
}

impl<'a> Bridge<'a> {
    fn open(s: &'a BridgeSettings) -> Result<Self, BridgeError> {
        wire_contract::validate_instance(&s.instance)?;
        let config = crate::zenoh_config(s)?;
        let session = zenoh::open(config).wait().map_err(|e| zerr("opening the session", e))?;
        let node = ports::create_node(&s.instance, NODE_BRIDGE)?;
        let iox_config = node.config().clone();
        let inst = s.instance.as_str();
        let mut outs = Vec::new();
        let mut ins = Vec::new();
        let counts = ROUTES
            .iter()
            .map(|r| StreamCount {
                stream: r.stream.name(),
                ..StreamCount::default()
            })
            .collect();
        for route in ROUTES {
            let Some((open_out, _)) = route.ports else { continue };
            let key = key_expr(inst, route.stream);
            if route.direction.sent_by(s.side) {
                let sub = open_out(&node, inst, route.stream)?;
                let publisher = session
                    .declare_publisher(key.clone())
                    .congestion_control(CongestionControl::Block)
                    .express(true)
                    // Only to the other host: this session's own subscribers (events) must
                    // not get it back.
                    .allowed_destination(Locality::Remote)
                    .wait()
                    .map_err(|e| zerr(format!("declaring a publisher on {key}"), e))?;
                outs.push(OutSlot { route, sub, publisher });
            }
            if route.direction.sent_by(s.side.other()) {
                // Zenoh's callback stamps each sample's arrival and queues it (blocking when
                // the queue is full, as Zenoh's own FIFO channel does).
                let (tx, rx) = mpsc::sync_channel::<Arrived>(INWARD_QUEUE);
                let stamp = move |sample: Sample| {
                    let _ = tx.send((monotonic_ns(), sample));
                };
                let sub = session
                    .declare_subscriber(key.clone())
                    .with((stamp, rx))
                    .allowed_origin(Locality::Remote)
                    .wait()
                    .map_err(|e| zerr(format!("declaring a subscriber on {key}"), e))?;
                let notifies = ROUTES
                    .iter()
                    .find(|n| n.carried == Carried::NotifiedAfter(route.stream))
                    .map(|n| n.stream);
                ins.push(InSlot {
                    route,
                    sub,
                    notifies,
                    last: None,
                });
            }
        }
        let remote_key = alive_key(inst, s.side.other());
        let remote_alive = session
            .liveliness()
            .declare_subscriber(remote_key.clone())
            .history(true)
            .with(FifoChannel::new(64))
            .wait()
            .map_err(|e| zerr(format!("subscribing to the liveliness of {remote_key}"), e))?;
        let events = ports::open_stream::<Event>(&node, inst, Stream::Events)?;
        let refusals = ports::publisher(&events, inst, Stream::Events)?;
        let own = vec![refusals.id()];
        let timing_pub = match s.side {
            Side::Plant => {
                let service = ports::open_stream::<BridgeTiming>(&node, inst, Stream::BridgeTiming)?;
                Some(ports::publisher(&service, inst, Stream::BridgeTiming)?)
            }
            Side::Controller => None,
        };
        Ok(Self {
            s,
            _node: node,
            iox_config,
            session,
            outs,
            ins,
            counts,
            remote_alive,
            remote_seen: false,
            remote_gone_at: None,
            proxy: None,
            own,
            refusals,
            token: None,
            local_alive: false,
            next_local_check: Instant::now(),
            delayed: VecDeque::with_capacity(INWARD_QUEUE),
            report: BridgeReport::default(),
            timing_pub,
            sent: SeqRing::default(),
            arrivals: SeqRing::default(),
        })
    }

    fn count(&mut self, stream: Stream) -> &mut StreamCount {
        let i = ROUTES.iter().position(|r| r.stream == stream).unwrap_or(0);
        &mut self.counts[i]
    }

    /// One pass: local samples out, network samples in, liveness. Whether anything moved.
    fn step(&mut self) -> Result<bool, BridgeError> {
        let mut busy = false;
        // Local to network.
        let side = self.s.side;
        for i in 0..self.outs.len() {
            let mut put_errors = 0;
            let mut turnarounds = 0;
            let slot = &mut self.outs[i];
            let publisher = &slot.publisher;
            let stream = slot.route.stream;
            let (sent, arrivals) = (&mut self.sent, &mut self.arrivals);
            let drained = slot.sub.drain(&self.own, &mut |bytes| {
                // Only the two timed streams read the clocks (the thread's CPU clock is a
                // system call, not the vDSO).
                let ok = match (side, stream) {
                    // The plant's end keeps when it put each sensor sample (the step's start
                    // on the link) and its work on it.
                    (Side::Plant, Stream::Sensor) => {
                        let put_ns = monotonic_ns();
                        let start_cpu = thread_cpu_ns();
                        let ok = publisher.put(bytes).wait().is_ok();
                        if let Some(s) = decode::<SensorSample>(bytes)
                            && s.flags & SENSOR_FLAG_END_OF_RUN == 0
                        {
                            let cpu = thread_cpu_ns().saturating_sub(start_cpu);
                            let out = Outbound::new(s.published_monotonic_ns, put_ns, monotonic_ns(), cpu);
                            sent.put(s.sequence, out);
                        }
                        ok
                    }
                    // The controller's end attaches its turnaround to the answer.
                    (Side::Controller, Stream::Actuator) => {
                        let start_ns = monotonic_ns();
                        let start_cpu = thread_cpu_ns();
                        let turnaround = decode::<ActuatorSample>(bytes).and_then(|a| {
                            let (arrived_ns, cost_ns, cpu_ns) = arrivals.take(a.answers_sequence)?;
                            let cpu = thread_cpu_ns().saturating_sub(start_cpu);
                            let put_ns = monotonic_ns();
                            Some(Turnaround {
                                answers_sequence: a.answers_sequence,
                                turnaround_ns: put_ns.saturating_sub(arrived_ns),
                                bridge_cost_ns: cost_ns.saturating_add(put_ns.saturating_sub(start_ns)),
                                bridge_cpu_ns: cpu_ns.saturating_add(cpu),
                            })
                        });
                        turnarounds += u64::from(turnaround.is_some());
                        publisher
                            .put(bytes)
                            .attachment(turnaround.map(|t| t.to_bytes()))
                            .wait()
                            .is_ok()
                    }
                    _ => publisher.put(bytes).wait().is_ok(),
                };
                if !ok {
                    put_errors += 1;
                }
            });
            busy |= drained.sent + drained.own > 0;
            self.report.errors += drained.errors + put_errors;
            self.report.turnarounds_sent += turnarounds;
            self.count(stream).out += drained.sent;
        }
        // Network to local (through the delay, if one is injected: a sample counts as arrived
        // when its delay is over, the delay standing for the link).
        let delay_ns = u64::try_from(self.s.delay.as_nanos()).unwrap_or(u64::MAX);
        for i in 0..self.ins.len() {
            while let Ok((arrived_ns, sample)) = self.ins[i].sub.try_recv() {
                busy = true;
                if sample.kind() != SampleKind::Put {
                    continue;
                }
                if delay_ns == 0 {
                    self.deliver(i, arrived_ns, &sample);
                } else {
                    self.delayed
                        .push_back((i, (arrived_ns.saturating_add(delay_ns), sample)));
                }
            }
        }
        if !self.delayed.is_empty() {
            let now_ns = monotonic_ns();
            while self.delayed.front().is_some_and(|(_, (due, _))| *due <= now_ns) {
                if let Some((i, (arrived_ns, sample))) = self.delayed.pop_front() {
                    self.deliver(i, arrived_ns, &sample);
                    busy = true;
                }
            }
        }
        self.liveness(Instant::now())?;
        self.report_refused_peers();
        Ok(busy)
    }

    /// Reports the network peers Zenoh refused since the last pass, on `events`
    /// (`PEER_REFUSED`, value: refused so far) and in the log.
    fn report_refused_peers(&mut self) {
        let (refused, not_kept) = crate::peer_refusals::take();
        for r in refused {
            self.report.peers_refused += 1;
            let text = r.text();
            log(self.s, &text);
            let e = Event::new(
                EventKind::PeerRefused,
                0,
                wire_contract::clock::monotonic_ns(),
                self.report.peers_refused as f64,
                &format!("bridge: {text}"),
            );
            if self.refusals.send_copy(e).is_err() {
                self.report.errors += 1;
            }
        }
        self.report.peers_refused += not_kept;
    }

    /// Republishes one sample from the network (arrived at `arrived_ns`) through the proxy,
    /// then notifies the event service that announces it, and keeps the bridge's timing.
    fn deliver(&mut self, i: usize, arrived_ns: u64, sample: &Sample) {
        let stream = self.ins[i].route.stream;
        let timed = self.timed_inward(stream);
        let start_ns = monotonic_ns();
        let start_cpu = if timed { thread_cpu_ns() } else { 0 };
        let bytes = sample.payload().to_bytes();
        let history = ports::history_size(stream) > 0;
        if history {
            self.ins[i].last = Some(bytes.to_vec());
        }
        let Some(proxy) = self.proxy.as_mut() else {
            self.count(stream).dropped += 1;
            return;
        };
        let Some(port) = proxy.inward[i].as_mut() else {
            self.count(stream).dropped += 1;
            return;
        };
        match port.publish(&bytes) {
            Ok(()) => {
                let notifies = self.ins[i].notifies;
                let mut notified = 0;
                if let Some(n) = notifies
                    && let Some((_, notifier)) = proxy.notifiers.iter().find(|(s, _)| *s == n)
                {
                    // `MissedDeadline` is reported after the notification went out (contract).
                    let _ = notifier.notify();
                    notified = 1;
                }
                let c = self.count(stream);
                c.delivered += 1;
                c.notified += notified;
                if timed {
                    let inbound = Inbound {
                        received_ns: arrived_ns,
                        republish_ns: start_ns,
                        done_ns: monotonic_ns(),
                        cpu_ns: thread_cpu_ns().saturating_sub(start_cpu),
                    };
                    self.keep_timing(stream, &bytes, sample, inbound);
                }
            }
            Err(crate::routes::Refusal::WrongSize { got, expected }) => {
                self.count(stream).refused += 1;
                let text = format!("bridge: {} sample of {got} bytes, expected {expected}", stream.name());
                let e = Event::new(
                    EventKind::SampleRefused,
                    0,
                    wire_contract::clock::monotonic_ns(),
                    f64::from(Answer::BadVersion.code()),
                    &text,
                );
                if self.refusals.send_copy(e).is_err() {
                    self.report.errors += 1;
                }
            }
            Err(crate::routes::Refusal::Send(_)) => self.report.errors += 1,
        }
    }

    /// Whether this end keeps timing of the samples of `stream` it delivers: the sensor
    /// samples at the controller's end, the answers at the plant's ([`Self::keep_timing`]).
    fn timed_inward(&self, stream: Stream) -> bool {
        matches!(
            (self.s.side, stream),
            (Side::Controller, Stream::Sensor) | (Side::Plant, Stream::Actuator)
        )
    }

    /// The bridge's timing of a delivered sample: on the controller's end, the arrival of a
    /// sensor sample; on the plant's end, the `bridge_timing` sample of an answer.
    fn keep_timing(&mut self, stream: Stream, bytes: &[u8], sample: &Sample, inbound: Inbound) {
        match (self.s.side, stream) {
            (Side::Controller, Stream::Sensor) => {
                if let Some(s) = decode::<SensorSample>(bytes) {
                    let cost_ns = inbound.done_ns.saturating_sub(inbound.republish_ns);
                    self.arrivals
                        .put(s.sequence, (inbound.received_ns, cost_ns, inbound.cpu_ns));
                }
            }
            (Side::Plant, Stream::Actuator) => {
                let Some(a) = decode::<ActuatorSample>(bytes) else {
                    return;
                };
                let Some(out) = self.sent.take(a.answers_sequence) else {
                    self.report.unmatched_answers += 1;
                    return;
                };
                let remote = sample.attachment().map(|z| Turnaround::from_bytes(&z.to_bytes()));
                let (t, refused) = timing::bridge_timing(a.answers_sequence, out, inbound, remote);
                if refused.is_some() {
                    self.report.malformed_attachments += 1;
                }
                if !t.turnaround_known() {
                    self.report.timing_without_turnaround += 1;
                }
                if let Some(p) = &self.timing_pub {
                    if p.send_copy(t).is_ok() {
                        self.report.timing_published += 1;
                    } else {
                        self.report.errors += 1;
                    }
                }
            }
            _ => {}
        }
    }

    fn liveness(&mut self, now: Instant) -> Result<(), BridgeError> {
        // The remote side's token.
        while let Ok(Some(sample)) = self.remote_alive.try_recv() {
            match sample.kind() {
                SampleKind::Put => {
                    self.remote_seen = true;
                    self.remote_gone_at = None;
                }
                SampleKind::Delete => {
                    self.remote_seen = false;
                    self.remote_gone_at = Some(now);
                }
            }
        }
        let linger = match self.s.side {
            Side::Plant => Duration::ZERO,
            Side::Controller => CONTROLLER_SIDE_LINGER,
        };
        if self.remote_seen && self.proxy.is_none() {
            self.proxy_up()?;
        } else if !self.remote_seen
            && self.proxy.is_some()
            && self.remote_gone_at.is_none_or(|t| now.duration_since(t) >= linger)
        {
            self.proxy_down(&format!(
                "the remote {} is gone (token withdrawn or link lost)",
                self.s.side.other().name()
            ));
        }
        // The local peer, and this side's token.
        if now >= self.next_local_check {
            self.next_local_check = now + LOCAL_CHECK;
            self.local_alive = matches!(
                ports::peer_status(&self.iox_config, self.s.side.role()),
                Ok(PeerStatus::Alive)
            );
        }
        let declare = self.local_alive
            && match self.s.side {
                Side::Plant => true,
                Side::Controller => self.proxy.is_some(),
            };
        if declare && self.token.is_none() {
            let key = alive_key(&self.s.instance, self.s.side);
            let token = self
                .session
                .liveliness()
                .declare_token(key.clone())
                .wait()
                .map_err(|e| zerr(format!("declaring the liveliness token {key}"), e))?;
            self.token = Some(token);
            log(self.s, &format!("local {} alive: declared {key}", self.s.side.name()));
        } else if !declare && let Some(token) = self.token.take() {
            if let Err(e) = token.undeclare().wait() {
                log(self.s, &format!("withdrawing the liveliness token: {e}"));
            }
            log(self.s, &format!("local {} gone: token withdrawn", self.s.side.name()));
        }
        Ok(())
    }

    /// The remote peer is alive: its node and publishers on this host.
    fn proxy_up(&mut self) -> Result<(), BridgeError> {
        let inst = self.s.instance.as_str();
        let remote = self.s.side.other();
        let node = ports::create_node(inst, remote.role())?;
        let mut inward = Vec::with_capacity(self.ins.len());
        for slot in &self.ins {
            let port = match slot.route.ports {
                Some((_, open_in)) => Some(open_in(&node, inst, slot.route.stream)?),
                None => None,
            };
            inward.push(port);
        }
        let mut notifiers = Vec::new();
        for r in ROUTES.iter().filter(|r| r.direction.sent_by(remote)) {
            if let Carried::NotifiedAfter(_) = r.carried {
                let service = ports::open_event(&node, inst, r.stream, self.s.event_deadline)?;
                notifiers.push((r.stream, ports::notifier(&service, inst, r.stream)?));
            }
        }
        self.own = std::iter::once(self.refusals.id())
            .chain(inward.iter().flatten().map(|p| p.id()))
            .collect();
        let mut proxy = Proxy {
            inward,
            notifiers,
            _node: node,
        };
        // A stream with history (the controller's info) gets its last sample again.
        for (i, slot) in self.ins.iter().enumerate() {
            if let (Some(last), Some(port)) = (&slot.last, proxy.inward[i].as_mut())
                && port.publish(last).is_err()
            {
                self.report.errors += 1;
            }
        }
        self.proxy = Some(proxy);
        self.report.proxy_ups += 1;
        log(
            self.s,
            &format!("remote {} alive: proxy node `{}` up", remote.name(), remote.role()),
        );
        Ok(())
    }

    fn proxy_down(&mut self, why: &str) {
        if let Some(p) = self.proxy.take() {
            drop(p);
            self.own = vec![self.refusals.id()];
            self.report.proxy_downs += 1;
            let remote = self.s.side.other();
            log(self.s, &format!("{why}: proxy node `{}` down", remote.role()));
        }
    }
}
