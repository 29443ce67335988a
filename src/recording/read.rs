//! Reading a recording back: its metadata and its messages by channel, decoded from CDR; and
//! merging the plant's and the controller's files of one run into one.

use super::msgs::{IdentityMsg, RecordMessage};
use super::world::WorldMessages;
use super::{add_channels, open_mcap, Channel, RecordTarget, Role};
use crate::settings::Settings;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::Read;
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

/// What a recording holds, read record by record.
enum Item {
    /// A message of one of our channels.
    Message(Message),
    /// A message on a channel that is not ours.
    Foreign,
    /// A metadata record.
    Metadata(mcap::records::Metadata),
    /// The footer: the file was ended.
    Footer,
}

/// A recording read from its file one record at a time, chunk by chunk (a chunk is checked
/// whole before its messages come out), so that memory holds a chunk, not the file.
struct RecordStream {
    path: PathBuf,
    file: File,
    reader: LinearReader,
    /// Our channel of each channel id of the file (`None`: not ours).
    channels: HashMap<u16, Option<Channel>>,
    /// Whether a record was read: an error before it means the file is not MCAP at all.
    started: bool,
}

impl RecordStream {
    fn open(path: &Path) -> Result<RecordStream, String> {
        let file = File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        // A killed process's file stops short of its end magic, possibly inside a chunk.
        let options = LinearReaderOptions::default().with_skip_end_magic(true).with_validate_chunk_crcs(true).with_prevalidate_chunk_crcs(true);
        Ok(RecordStream { path: path.to_path_buf(), file, reader: LinearReader::new_with_options(options), channels: HashMap::new(), started: false })
    }

    /// The next item; `None` at the file's end or where it stops being readable (a torn chunk
    /// of a killed process); an error only for a file that is not MCAP or cannot be read.
    fn next_item(&mut self) -> Result<Option<Item>, String> {
        let bad = |path: &Path, e: String| format!("{} is not a readable MCAP file: {e}", path.display());
        loop {
            let event = match self.reader.next_event() {
                None => return Ok(None),
                Some(Err(_)) if self.started => return Ok(None),
                Some(Err(e)) => return Err(bad(&self.path, e.to_string())),
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let read = self.file.read(self.reader.insert(need)).map_err(|e| format!("cannot read {}: {e}", self.path.display()))?;
                    self.reader.notify_read(read);
                }
                LinearReadEvent::Record { opcode, data } => {
                    self.started = true;
                    let Ok(record) = mcap::parse_record(opcode, data) else { return Ok(None) };
                    match record {
                        Record::Channel(c) => {
                            self.channels.insert(c.id, Channel::of_topic(&c.topic));
                        }
                        Record::Message { header, data } => {
                            return Ok(Some(match self.channels.get(&header.channel_id).copied().flatten() {
                                Some(channel) => Item::Message(Message {
                                    channel,
                                    log_time: header.log_time,
                                    publish_time: header.publish_time,
                                    data: data.into_owned(),
                                }),
                                None => Item::Foreign,
                            }));
                        }
                        Record::Metadata(m) => return Ok(Some(Item::Metadata(m))),
                        Record::Footer(_) => return Ok(Some(Item::Footer)),
                        _ => {}
                    }
                }
            }
        }
    }
}

/// The next message of `stream`, keeping the metadata records on the way.
fn next_message(stream: &mut RecordStream, metadata: &mut Vec<mcap::records::Metadata>) -> Result<Option<Message>, String> {
    while let Some(item) = stream.next_item()? {
        match item {
            Item::Message(m) => return Ok(Some(m)),
            Item::Metadata(m) => metadata.push(m),
            Item::Foreign | Item::Footer => {}
        }
    }
    Ok(None)
}

impl Recorded {
    /// Reads the file at `path`.
    pub fn open(path: &Path) -> Result<Recorded, String> {
        let mut stream = RecordStream::open(path)?;
        // A file that was ended has a footer; one whose process was killed stops short of it.
        let mut recorded = Recorded { truncated: true, ..Recorded::default() };
        while let Some(item) = stream.next_item()? {
            match item {
                Item::Message(m) => recorded.messages.push(m),
                Item::Foreign => recorded.foreign += 1,
                Item::Metadata(m) => {
                    recorded.metadata.insert(m.name, m.metadata);
                }
                Item::Footer => recorded.truncated = false,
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

    /// The world its runs flew (`world` in each role's metadata; `paper` in a file from before
    /// the metadata named it); an error if its roles name different ones.
    pub fn world(&self) -> Result<String, String> {
        let mut worlds: Vec<&str> =
            self.roles().iter().filter_map(|r| self.started(*r)).map(|m| m.get("world").map_or("paper", String::as_str)).collect();
        worlds.sort_unstable();
        worlds.dedup();
        match worlds.as_slice() {
            [] => Err("the recording has no attitude-rt metadata".into()),
            [one] => Ok(one.to_string()),
            _ => Err(format!("the recording's roles name different worlds: {}", worlds.join(", "))),
        }
    }

    /// The controller the plant judged: the last identity it took, if any came.
    pub fn judged(&self) -> Result<Option<IdentityMsg>, String> {
        Ok(self.decode::<IdentityMsg>(Channel::PlantIdentity)?.into_iter().rev().find(|i| i.accepted))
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

/// Writes the recordings `parts` (the processes of one run of a world that records `M`) into
/// one file at `to`: every channel and metadata record of each, the messages in log-time order, each part's own order
/// kept. The parts are read side by side, a chunk at a time: memory holds chunks, not files.
pub fn merge<M: WorldMessages>(parts: &[PathBuf], to: &RecordTarget) -> Result<(), String> {
    let path = &to.path;
    let failed = |e: mcap::McapError| format!("writing {}: {e}", path.display());
    let mut streams: Vec<RecordStream> = parts.iter().map(|p| RecordStream::open(p)).collect::<Result<_, _>>()?;
    let (mut writer, mut ids) = open_mcap::<M>(to, std::iter::empty()).map_err(|e| e.to_string())?;
    let mut metadata = Vec::new();
    // Each part's next message, read ahead; `None` once the part has no more.
    let mut heads: Vec<Option<Message>> = Vec::with_capacity(streams.len());
    for stream in &mut streams {
        heads.push(next_message(stream, &mut metadata)?);
    }
    // Every channel of the parts, those without messages too (a part declares its role's
    // channels before its first message).
    let mut declared: Vec<Channel> = streams.iter().flat_map(|s| s.channels.values().flatten().copied()).collect();
    declared.sort();
    declared.dedup();
    add_channels::<M>(&mut writer, &mut ids, declared.into_iter(), path).map_err(|e| e.to_string())?;
    let mut sequence = 0u32;
    loop {
        let earliest = (0..heads.len()).filter(|i| heads[*i].is_some()).min_by_key(|i| heads[*i].as_ref().map(|m| m.log_time));
        let Some(i) = earliest else { break };
        let Some(m) = heads[i].take() else { break };
        if ids[m.channel.index()] == 0 {
            add_channels::<M>(&mut writer, &mut ids, std::iter::once(m.channel), path).map_err(|e| e.to_string())?;
        }
        let header =
            mcap::records::MessageHeader { channel_id: ids[m.channel.index()], sequence, log_time: m.log_time, publish_time: m.publish_time };
        sequence = sequence.wrapping_add(1);
        writer.write_to_known_channel(&header, &m.data).map_err(failed)?;
        heads[i] = next_message(&mut streams[i], &mut metadata)?;
    }
    for m in &metadata {
        writer.write_metadata(m).map_err(failed)?;
    }
    writer.finish().map_err(failed)?;
    Ok(())
}
