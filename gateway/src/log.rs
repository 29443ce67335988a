//! What Zenoh warns of, on the gateway's standard error: a connection its TLS listener refused
//! (no certificate, one the loop's CA did not sign) is named as a refused connection with its
//! reason. Zenoh's own events below a warning are never enabled, so its hot paths stay free.

use tracing::field::{Field, Visit};
use tracing::subscriber::Interest;
use tracing::{Event, Level, Metadata, Subscriber};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

/// Prints Zenoh's warnings and errors, a refused TLS connection as one, naming `listening`.
struct ZenohWarnings {
    listening: String,
}

/// Whether an event is one this log prints: Zenoh's, at warning or error.
fn printed(metadata: &Metadata<'_>) -> bool {
    metadata.target().starts_with("zenoh") && *metadata.level() <= Level::WARN
}

/// The `message` field of an event.
#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl<S: Subscriber> Layer<S> for ZenohWarnings {
    fn register_callsite(&self, metadata: &'static Metadata<'static>) -> Interest {
        if printed(metadata) {
            Interest::always()
        } else {
            Interest::never()
        }
    }

    fn enabled(&self, metadata: &Metadata<'_>, _: Context<'_, S>) -> bool {
        printed(metadata)
    }

    fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
        let mut message = Message::default();
        event.record(&mut message);
        if let Some(line) = line(event.metadata().target(), &message.0, &self.listening) {
            eprintln!("{line}");
        }
    }
}

/// The log line of a Zenoh event of `target` saying `message`; none for the warnings of the
/// gateway's own choices: the server's name is not checked (security::tls_settings), and gossip
/// is off (a gateway has one peer, named by its endpoints: no data crosses a third).
fn line(target: &str, message: &str, listening: &str) -> Option<String> {
    if message.starts_with("Skipping name verification") || message.starts_with("Gossip is disabled") {
        return None;
    }
    // The TLS listener's accept error carries a hint meant for running out of file handles.
    Some(match message.split_once(". Hint: increase the system open file limit") {
        Some((reason, _)) if target.starts_with("zenoh_link_tls") => format!("gateway: refused a connection on {listening}: {reason}"),
        _ => format!("gateway: zenoh ({target}): {message}"),
    })
}

/// Sends Zenoh's warnings to standard error for a gateway listening on `listen`; once per
/// process (a second call changes nothing).
pub fn install(listen: &[String]) {
    let listening = if listen.is_empty() { "no endpoint".to_string() } else { listen.join(", ") };
    let _ = tracing::subscriber::set_global_default(tracing_subscriber::registry().with(ZenohWarnings { listening }));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_tls_handshake_is_named_with_its_reason_and_other_warnings_pass_as_they_are() {
        let refused = line("zenoh_link_tls::unicast", "peer sent no certificates. Hint: increase the system open file limit.", "tls/10.0.0.1:7447");
        assert_eq!(refused.as_deref(), Some("gateway: refused a connection on tls/10.0.0.1:7447: peer sent no certificates"));
        assert_eq!(line("zenoh::net::runtime", "Unable to connect", "x").as_deref(), Some("gateway: zenoh (zenoh::net::runtime): Unable to connect"));
        assert_eq!(line("zenoh_link_tls::utils", "Skipping name verification of TLS server", "x"), None);
        assert_eq!(line("zenoh::net::routing::hat::peer", "Gossip is disabled: cannot de-duplicate data", "x"), None);
    }
}
