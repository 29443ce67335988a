//! Live statistics of a running loop: the `P/stats` service, on which the plant and the
//! controller each publish an [`attitude_wire::statistics::StatsSample`] about ten times a second,
//! from a thread of their own, never from the control cycle (`docs/wire-format.md`, "Statistics").

use crate::transport::{iceoryx2_config, open_node, setup_error, TransportError};
use attitude_wire::statistics::StatsSample;
use iceoryx2::prelude::*;
use iceoryx2::service::Service;

/// Snapshots kept per publisher for a subscriber that connects late.
const HISTORY: usize = 1;
/// Snapshots a subscriber buffers between two reads.
const BUFFER: usize = 64;

/// The service name of a loop's statistics.
pub fn stats_service_name(prefix: &str) -> String {
    format!("{prefix}/stats")
}

fn open_stats<S: Service>(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, StatsSample, ()>, TransportError> {
    let service_name: ServiceName = name.try_into().map_err(|e| setup_error("use service name", name, e))?;
    node.service_builder(&service_name)
        .publish_subscribe::<StatsSample>()
        .max_publishers(2)
        .max_subscribers(8)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(HISTORY)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| setup_error("open or create service", name, e))
}

/// A process's publisher of its snapshots, owned by its statistics thread.
pub struct StatsPublisher<S: Service> {
    publisher: iceoryx2::port::publisher::Publisher<S, StatsSample, ()>,
    service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, StatsSample, ()>,
    _node: Node<S>,
}

impl<S: Service> StatsPublisher<S> {
    /// Opens `P/stats` in `domain` for publishing.
    pub fn open(domain: &str, prefix: &str) -> Result<Self, TransportError> {
        let name = stats_service_name(prefix);
        let node = open_node::<S>(&iceoryx2_config(domain)?, "attitude-rt-stats")?;
        let service = open_stats(&node, &name)?;
        let publisher = service.publisher_builder().create().map_err(|e| setup_error("create publisher on", &name, e))?;
        Ok(StatsPublisher { publisher, service, _node: node })
    }

    /// Subscribers connected now (monitors). What a publisher sent and a subscriber has not
    /// read yet is gone with the publisher.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Publishes one snapshot.
    pub fn publish(&self, sample: &StatsSample) -> Result<(), TransportError> {
        self.publisher.send_copy(*sample).map(|_| ()).map_err(|e| setup_error("send on", "stats", e))
    }
}

/// A monitor's subscription to one loop's snapshots.
pub struct StatsSubscriber<S: Service> {
    subscriber: iceoryx2::port::subscriber::Subscriber<S, StatsSample, ()>,
    _node: Node<S>,
}

impl<S: Service> StatsSubscriber<S> {
    /// Subscribes to `P/stats` in `domain`.
    pub fn open(domain: &str, prefix: &str) -> Result<Self, TransportError> {
        let name = stats_service_name(prefix);
        let node = open_node::<S>(&iceoryx2_config(domain)?, "attitude-rt-monitor")?;
        let subscriber = open_stats(&node, &name)?.subscriber_builder().create().map_err(|e| setup_error("create subscriber on", &name, e))?;
        Ok(StatsSubscriber { subscriber, _node: node })
    }

    /// The next buffered snapshot of either process, if any.
    pub fn try_receive(&self) -> Result<Option<StatsSample>, TransportError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(setup_error("receive on", "stats", e)),
        }
    }
}

/// The prefixes of the loops that publish statistics in `domain`, sorted.
pub fn loops<S: Service>(domain: &str) -> Result<Vec<String>, TransportError> {
    let config = iceoryx2_config(domain)?;
    let mut prefixes = Vec::new();
    S::list(&config, |details| {
        if let Some(prefix) = details.static_details.name().as_str().strip_suffix("/stats") {
            prefixes.push(prefix.to_string());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| setup_error("list services of domain", domain, e))?;
    prefixes.sort();
    prefixes.dedup();
    Ok(prefixes)
}
