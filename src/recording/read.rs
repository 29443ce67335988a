//! Reading a recording back: its metadata and its messages by channel, decoded from CDR; and
//! merging the plant's and the controller's files of one run into one.

use super::msgs::RecordMessage;
use super::{open_mcap, Channel, RecordTarget, Role};
use crate::settings::Settings;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One message of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Its channel.
    pub channel: Channel,
    /// Its log time [ns]: CLOCK_MONOTONIC of the recording process (simulation time in sim).
    pub log_time: u64,
    /// Its simulation time [ns].
    pub publish_time: u64,
    /// The CDR-encoded message.
    pub data: Vec<u8>,
}

/// A recording read into memory.
#[derive(Debug, Clone, Default)]
pub struct Recorded {
    /// The metadata records by name (`attitude_rt.<role>`, `attitude_rt.<role>.end`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The messages of our channels, in file order (each channel's in the order recorded).
    pub messages: Vec<Message>,
    /// Messages on channels that are not ours.
    pub foreign: u64,
    /// Whether the file ends before its summary: its process was killed (what it flushed before
    /// is read).
    pub truncated: bool,
}

impl Recorded {
    /// Reads the file at `path`.
    pub fn open(path: &Path) -> Result<Recorded, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let bad = |e: mcap::McapError| format!("{} is not a readable MCAP file: {e}", path.display());
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(format!("{} is not a readable MCAP file: it does not start with MCAP's magic bytes", path.display()));
        }
        let mut recorded = Recorded::default();
        let lenient = mcap::read::Options::IgnoreEndMagic.into();
        // A file that was ended has a footer; one whose process was killed stops short of it.
        recorded.truncated = true;
        for record in mcap::read::LinearReader::new_with_options(&bytes, lenient).map_err(bad)? {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => {
                    recorded.metadata.insert(m.name, m.metadata);
                }
                Ok(mcap::records::Record::Footer(_)) => recorded.truncated = false,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        for message in mcap::MessageStream::new_with_options(&bytes, lenient).map_err(bad)? {
            let Ok(message) = message else {
                recorded.truncated = true;
                break;
            };
            match Channel::of_topic(&message.channel.topic) {
                Some(channel) => recorded.messages.push(Message {
                    channel,
                    log_time: message.log_time,
                    publish_time: message.publish_time,
                    data: message.data.into_owned(),
                }),
                None => recorded.foreign += 1,
            }
        }
        Ok(recorded)
    }

    /// The messages of `channel`, decoded, in the order recorded.
    pub fn decode<M: RecordMessage>(&self, channel: Channel) -> Result<Vec<M>, String> {
        self.messages
            .iter()
            .filter(|m| m.channel == channel)
            .map(|m| cdr::deserialize::<M>(&m.data).map_err(|e| format!("a message on {} does not decode as {}: {e}", channel.topic(), M::NAME)))
            .collect()
    }

    /// How many messages `channel` has.
    pub fn count(&self, channel: Channel) -> usize {
        self.messages.iter().filter(|m| m.channel == channel).count()
    }

    /// The roles whose processes recorded into this file.
    pub fn roles(&self) -> Vec<Role> {
        [Role::Plant, Role::Controller, Role::Sim].into_iter().filter(|r| self.metadata.contains_key(&start_name(*r))).collect()
    }

    /// What `role` wrote when it started: settings, versions, host.
    pub fn started(&self, role: Role) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(&start_name(role))
    }

    /// What `role` wrote when it ended: exit reason, real-time settings, dropped records;
    /// `None` if it did not end the file (it was killed).
    pub fn ended(&self, role: Role) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(&format!("{}.end", start_name(role)))
    }

    /// The settings `role` ran with.
    pub fn settings(&self, role: Role) -> Result<Settings, String> {
        let started = self.started(role).ok_or_else(|| format!("the recording has no {} metadata", role.name()))?;
        let text = started.get("settings").ok_or("the recording's metadata has no settings")?;
        Settings::from_toml(text).map_err(|e| format!("the recorded settings do not parse: {e}"))
    }

    /// The records `role` dropped because its ring was full, by channel topic.
    pub fn dropped(&self, role: Role) -> BTreeMap<String, u64> {
        self.ended(role)
            .map(|end| end.iter().filter_map(|(k, v)| Some((k.strip_prefix("dropped")?.to_string(), v.parse().unwrap_or(u64::MAX)))).collect())
            .unwrap_or_default()
    }
}

fn start_name(role: Role) -> String {
    format!("attitude_rt.{}", role.name())
}

/// Writes the recordings `parts` (the processes of one run) into one file at `to`: every
/// channel and metadata record of each, the messages in log-time order, each part's own order
/// kept.
pub fn merge(parts: &[PathBuf], to: &RecordTarget) -> Result<(), String> {
    let parts: Vec<Recorded> = parts.iter().map(|p| Recorded::open(p)).collect::<Result<_, _>>()?;
    let path = &to.path;
    let failed = |e: mcap::McapError| format!("writing {}: {e}", path.display());
    let channels = Channel::ALL.into_iter().filter(|c| parts.iter().any(|p| p.count(*c) > 0 || p.roles().iter().any(|r| c.of_role(*r))));
    let (mut writer, ids) = open_mcap(to, channels).map_err(|e| e.to_string())?;
    let mut next: Vec<usize> = vec![0; parts.len()];
    let mut sequence = 0u32;
    loop {
        let earliest = (0..parts.len()).filter(|i| next[*i] < parts[*i].messages.len()).min_by_key(|i| parts[*i].messages[next[*i]].log_time);
        let Some(i) = earliest else { break };
        let m = &parts[i].messages[next[i]];
        next[i] += 1;
        let header = mcap::records::MessageHeader { channel_id: ids[m.channel.index()], sequence, log_time: m.log_time, publish_time: m.publish_time };
        sequence = sequence.wrapping_add(1);
        writer.write_to_known_channel(&header, &m.data).map_err(failed)?;
    }
    for part in &parts {
        for (name, metadata) in &part.metadata {
            writer.write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: metadata.clone() }).map_err(failed)?;
        }
    }
    writer.finish().map_err(failed)?;
    Ok(())
}
