//! ROS 2 bags as MCAP files: typed writing and streaming reading.

use crate::cdr::CdrError;
use crate::msg::RosMessage;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

pub use mcap::McapError;

/// What reading or writing a bag can fail with.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file could not be opened, read or written.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// `open`, `create`, `read`, `write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not an MCAP file.
    #[error("{path} is not an MCAP file: {what}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What it looks like instead.
        what: String,
    },
    /// The MCAP layer failed reading (a corrupt or truncated file).
    #[error("{}", chain(.0))]
    Mcap(#[from] McapError),
    /// Writing failed (the cause, e.g. a full disk, after the MCAP layer's words).
    #[error("write failed: {0}")]
    Write(String),
    /// A record declares a string or byte array longer than the record itself (the MCAP
    /// layer would allocate that length before finding out).
    #[error("{path}: record {record} (opcode 0x{opcode:02x}) is corrupt: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Which record (0-based, records inside chunks counted).
        record: u64,
        /// Its opcode.
        opcode: u8,
        /// What is wrong.
        what: String,
    },
    /// A message payload does not decode as its type.
    #[error("{topic}: message {index} does not decode as {schema}: {source}")]
    Decode {
        /// The topic.
        topic: String,
        /// Its index on the topic (0-based).
        index: u64,
        /// The message type.
        schema: String,
        /// The cause.
        source: CdrError,
    },
}

/// An error and its causes, `: `-separated.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let t = c.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        cause = c.source();
    }
    s
}

fn write_error(e: McapError) -> BagError {
    BagError::Write(chain(&e))
}

/// The largest record a reader accepts in a file smaller than this, bytes (512 MiB).
pub const RECORD_LIMIT: usize = 512 << 20;

/// The bag result type.
pub type Result<T, E = BagError> = std::result::Result<T, E>;

/// A channel of one message type in a [`BagWriter`].
#[derive(Debug)]
pub struct Topic<M> {
    id: u16,
    name: String,
    _m: PhantomData<fn(&M)>,
}

impl<M> Topic<M> {
    /// The topic's name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// Writes a ROS 2 bag: MCAP with the `ros2` profile, `ros2msg` schemas, CDR messages,
/// zstd-compressed chunks, message and chunk indexes and a summary.
pub struct BagWriter<W: Write + Seek> {
    inner: Option<mcap::Writer<W>>,
    schemas: BTreeMap<&'static str, u16>,
    sequence: BTreeMap<u16, u32>,
}

impl BagWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path`.
    ///
    /// # Errors
    /// When the file cannot be created.
    pub fn create(path: &Path) -> Result<Self> {
        let file = File::create(path).map_err(|source| BagError::Io {
            action: "create",
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::with_capacity(1 << 20, file))
    }
}

impl<W: Write + Seek> BagWriter<W> {
    /// Starts a bag on `w`.
    ///
    /// # Errors
    /// When the header cannot be written.
    pub fn new(w: W) -> Result<Self> {
        let inner = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("fruitcount-ros/", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4 << 20))
            .create(w)
            .map_err(write_error)?;
        Ok(Self {
            inner: Some(inner),
            schemas: BTreeMap::new(),
            sequence: BTreeMap::new(),
        })
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<W>> {
        self.inner
            .as_mut()
            .ok_or(BagError::Mcap(McapError::AttemptedWriteAfterFailure))
    }

    /// Adds a topic of message type `M` (its schema is written once per type).
    ///
    /// # Errors
    /// When the records cannot be written.
    pub fn topic<M: RosMessage>(&mut self, name: &str) -> Result<Topic<M>> {
        let schema = match self.schemas.get(M::NAME) {
            Some(&id) => id,
            None => {
                let text = M::schema();
                let id = self
                    .writer()?
                    .add_schema(M::NAME, "ros2msg", text.as_bytes())
                    .map_err(write_error)?;
                self.schemas.insert(M::NAME, id);
                id
            }
        };
        let id = self
            .writer()?
            .add_channel(schema, name, "cdr", &BTreeMap::new())
            .map_err(write_error)?;
        Ok(Topic {
            id,
            name: name.to_string(),
            _m: PhantomData,
        })
    }

    /// Writes `msg` on `topic`, logged and published at `time_ns`.
    ///
    /// # Errors
    /// When the write fails (the bag is then unusable).
    pub fn write<M: RosMessage>(&mut self, topic: &Topic<M>, time_ns: u64, msg: &M) -> Result<()> {
        let data = msg.encode();
        let seq = self.sequence.entry(topic.id).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: topic.id,
            sequence: *seq,
            log_time: time_ns,
            publish_time: time_ns,
        };
        *seq += 1;
        self.writer()?
            .write_to_known_channel(&header, &data)
            .map_err(write_error)?;
        Ok(())
    }

    /// Writes the summary, the indexes and the footer, and flushes.
    ///
    /// # Errors
    /// When any of it cannot be written: the file is then incomplete.
    pub fn finish(mut self) -> Result<W> {
        let mut w = self
            .inner
            .take()
            .ok_or(BagError::Mcap(McapError::AttemptedWriteAfterFailure))?;
        w.finish().map_err(write_error)?;
        let mut inner = w.into_inner();
        inner.flush().map_err(|e| BagError::Write(e.to_string()))?;
        Ok(inner)
    }
}

/// A [`Read`] that counts the bytes it hands out.
struct Counting<R> {
    inner: R,
    count: Arc<AtomicU64>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

/// A channel seen in a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// The topic.
    pub topic: String,
    /// The schema's name (`sensor_msgs/msg/Image`), empty without a schema.
    pub schema: String,
    /// The schema's encoding (`ros2msg`).
    pub schema_encoding: String,
    /// The message encoding (`cdr`).
    pub message_encoding: String,
    /// Messages read on it so far.
    pub messages: u64,
}

/// Streams the messages of an MCAP file in file order, keeping track of how far it got.
pub struct BagReader {
    path: PathBuf,
    corrupt: Option<CorruptRecord>,
    messages: mcap::io::MessageReader<Counting<BufReader<File>>>,
    bytes_read: Arc<AtomicU64>,
    size: u64,
    channels: BTreeMap<u16, ChannelInfo>,
    read: u64,
}

/// How the first bytes of a file that is not MCAP look.
fn sniff(head: &[u8]) -> String {
    if head.is_empty() {
        "it is empty".into()
    } else if head.starts_with(b"#ROSBAG") {
        "it is a ROS 1 bag (convert it, e.g. with `mcap convert`)".into()
    } else if head.starts_with(b"SQLite format 3") {
        "it is a rosbag2 SQLite file (convert it with `ros2 bag convert` to MCAP)".into()
    } else if head.starts_with(b"\x89PNG") {
        "it is a PNG image".into()
    } else if head.len() < mcap::MAGIC.len() && mcap::MAGIC.starts_with(head) {
        format!("it ends after {} bytes, inside the MCAP magic", head.len())
    } else {
        "it does not start with the MCAP magic".into()
    }
}

impl BagReader {
    /// Opens `path` and checks the MCAP magic.
    ///
    /// # Errors
    /// [`BagError::Io`] when it cannot be opened; [`BagError::NotMcap`].
    pub fn open(path: &Path) -> Result<Self> {
        let io = |action, source| BagError::Io {
            action,
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::open(path).map_err(|e| io("open", e))?;
        let size = file.metadata().map_err(|e| io("read", e))?.len();
        let mut head = Vec::with_capacity(16);
        (&mut file)
            .take(16)
            .read_to_end(&mut head)
            .map_err(|e| io("read", e))?;
        if !head.starts_with(mcap::MAGIC) {
            return Err(BagError::NotMcap {
                path: path.to_path_buf(),
                what: sniff(&head),
            });
        }
        file.rewind().map_err(|e| io("read", e))?;
        let bytes_read = Arc::new(AtomicU64::new(0));
        let source = Counting {
            inner: BufReader::with_capacity(1 << 20, file),
            count: Arc::clone(&bytes_read),
        };
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(
                // Records inside compressed chunks may be larger than the file; beyond this a
                // length is taken for corruption rather than allocated.
                usize::try_from(size)
                    .unwrap_or(usize::MAX)
                    .max(RECORD_LIMIT),
            );
        // Twice: the chunks themselves (whose headers must fit before the reader decompresses
        // them), then the records inside them. A record running beyond the end of the file is
        // found by both passes; the second counts the messages before it.
        let corrupt =
            match first_corrupt_record(path, options.clone().with_emit_chunks(true), size) {
                Some(c) if !c.beyond_end => Some(c),
                chunks => first_corrupt_record(path, options.clone().with_emit_chunks(false), size)
                    .or(chunks),
            };
        Ok(Self {
            path: path.to_path_buf(),
            corrupt,
            messages: mcap::io::MessageReader::new_with_options(source, options),
            bytes_read,
            size,
            channels: BTreeMap::new(),
            read: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's size, bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Bytes taken from the file so far (the reader reads ahead by up to a buffer).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read.load(Ordering::Relaxed)
    }

    /// Messages read so far.
    pub fn messages_read(&self) -> u64 {
        self.read
    }

    /// The channels seen so far, by id.
    pub fn channels(&self) -> impl Iterator<Item = &ChannelInfo> {
        self.channels.values()
    }

    /// The next message, `None` at the end of the file.
    ///
    /// # Errors
    /// A corrupt or truncated file; nothing is read after the first error.
    pub fn next_message(&mut self) -> Result<Option<mcap::Message<'static>>> {
        if let Some(c) = &self.corrupt
            && c.messages_before == self.read
        {
            return Err(BagError::Corrupt {
                path: self.path.clone(),
                record: c.record,
                opcode: c.opcode,
                what: c.what.clone(),
            });
        }
        match self.messages.next() {
            None => Ok(None),
            Some(Err(e)) => Err(e.into()),
            Some(Ok(m)) => {
                self.read += 1;
                let c = &m.channel;
                self.channels
                    .entry(c.id)
                    .or_insert_with(|| ChannelInfo {
                        topic: c.topic.clone(),
                        schema: c
                            .schema
                            .as_ref()
                            .map(|s| s.name.clone())
                            .unwrap_or_default(),
                        schema_encoding: c
                            .schema
                            .as_ref()
                            .map(|s| s.encoding.clone())
                            .unwrap_or_default(),
                        message_encoding: c.message_encoding.clone(),
                        messages: 0,
                    })
                    .messages += 1;
                Ok(Some(m))
            }
        }
    }
}

/// Decodes a message as `M`, checking its channel's schema name and encodings.
///
/// # Errors
/// [`BagError::Decode`] naming the topic and the message.
pub fn decode<M: RosMessage>(m: &mcap::Message<'_>, index: u64) -> Result<M> {
    let topic = &m.channel.topic;
    let schema = m
        .channel
        .schema
        .as_ref()
        .map(|s| s.name.as_str())
        .unwrap_or("");
    M::decode(&m.data).map_err(|source| BagError::Decode {
        topic: topic.clone(),
        index,
        schema: if schema.is_empty() {
            M::NAME.to_string()
        } else {
            schema.to_string()
        },
        source,
    })
}

/// The first record whose declared lengths exceed it, and how many messages come before it.
#[derive(Debug, Clone)]
struct CorruptRecord {
    messages_before: u64,
    record: u64,
    opcode: u8,
    what: String,
    /// Whether it runs beyond the end of the file (rather than a field beyond the record).
    beyond_end: bool,
}

/// How far beyond the end of the file a record may run before it is taken for corruption
/// rather than a truncation: the reader reserves a record's declared length before it reads
/// it, so this bounds what a lying length makes it allocate beyond the file's own size.
pub const BEYOND_END_LIMIT: u64 = 16 << 20;

/// Reads the file's records (the chunks, or the records inside them, as `options` say),
/// checking that every string, byte array and map a record declares fits in the record, and
/// that no record runs more than [`BEYOND_END_LIMIT`] beyond the end of the `size`-byte file:
/// the MCAP layer reserves a declared length before it reads, so a flipped length byte in a
/// 100-byte record could make it reserve gigabytes. Errors of the MCAP layer itself are left to
/// the real read.
fn first_corrupt_record(
    path: &Path,
    options: mcap::sans_io::LinearReaderOptions,
    size: u64,
) -> Option<CorruptRecord> {
    use mcap::sans_io::{LinearReadEvent, LinearReader};
    let mut file = BufReader::with_capacity(1 << 20, File::open(path).ok()?);
    let mut reader = LinearReader::new_with_options(options);
    let (mut record, mut messages, mut taken) = (0u64, 0u64, 0u64);
    loop {
        let need = match reader.next_event()? {
            Err(_) => return None,
            Ok(LinearReadEvent::ReadRequest(n)) => n,
            Ok(LinearReadEvent::Record { data, opcode }) => {
                if let Err(what) = record_fits(opcode, data) {
                    return Some(CorruptRecord {
                        messages_before: messages,
                        record,
                        opcode,
                        what,
                        beyond_end: false,
                    });
                }
                record += 1;
                messages += u64::from(opcode == 0x05);
                continue;
            }
        };
        let left = size.saturating_sub(taken);
        if need as u64 > left.saturating_add(BEYOND_END_LIMIT) {
            return Some(CorruptRecord {
                messages_before: messages,
                record,
                // The record's opcode is not known to the reader's caller before it is whole.
                opcode: file_byte(path, taken.saturating_sub(9)).unwrap_or(0),
                what: format!(
                    "it needs {need} more bytes at byte {taken}, and the file has {left} left"
                ),
                beyond_end: true,
            });
        }
        let buf = reader.insert(need);
        let n = file.read(buf).ok()?;
        taken += n as u64;
        reader.notify_read(n);
    }
}

/// The byte at `at` of the file, if it has one.
fn file_byte(path: &Path, at: u64) -> Option<u8> {
    use std::io::Seek;
    let mut f = File::open(path).ok()?;
    f.seek(std::io::SeekFrom::Start(at)).ok()?;
    let mut b = [0u8];
    f.read_exact(&mut b).ok()?;
    Some(b[0])
}

/// Walks a record body's variable-length fields (the MCAP specification's layouts).
fn record_fits(opcode: u8, body: &[u8]) -> std::result::Result<(), String> {
    struct Walk<'a> {
        body: &'a [u8],
        at: usize,
    }
    impl Walk<'_> {
        fn skip(&mut self, n: usize, what: &str) -> std::result::Result<(), String> {
            let left = self.body.len() - self.at;
            if n > left {
                return Err(format!(
                    "{what} of {n} bytes at byte {} of a {}-byte record",
                    self.at,
                    self.body.len()
                ));
            }
            self.at += n;
            Ok(())
        }
        fn len(&mut self, width: usize, what: &str) -> std::result::Result<usize, String> {
            let start = self.at;
            self.skip(width, what)?;
            let mut v = [0u8; 8];
            v[..width].copy_from_slice(&self.body[start..start + width]);
            Ok(usize::try_from(u64::from_le_bytes(v)).unwrap_or(usize::MAX))
        }
        /// A length of `width` bytes, then that many bytes (a string or a byte array).
        fn prefixed(&mut self, width: usize, what: &str) -> std::result::Result<(), String> {
            let n = self.len(width, what)?;
            self.skip(n, what)
        }
        fn string(&mut self, what: &str) -> std::result::Result<(), String> {
            self.prefixed(4, what)
        }
        /// A `map<string, string>`: its byte length, then pairs within it.
        fn string_map(&mut self, what: &str) -> std::result::Result<(), String> {
            let n = self.len(4, what)?;
            let end = self.at + n;
            self.skip(n, what)?;
            let mut inner = Walk {
                body: &self.body[..end],
                at: end - n,
            };
            while inner.at < end {
                inner.string(what)?;
                inner.string(what)?;
            }
            Ok(())
        }
    }
    let mut w = Walk { body, at: 0 };
    match opcode {
        // Header: profile, library.
        0x01 => {
            w.string("a profile string")?;
            w.string("a library string")
        }
        // Schema: id, name, encoding, data.
        0x03 => {
            w.skip(2, "a schema id")?;
            w.string("a schema name")?;
            w.string("a schema encoding")?;
            w.prefixed(4, "schema data")
        }
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => {
            w.skip(4, "channel ids")?;
            w.string("a topic")?;
            w.string("a message encoding")?;
            w.string_map("channel metadata")
        }
        // Chunk: times, uncompressed size and CRC, compression, records.
        0x06 => {
            w.skip(28, "chunk times, size and CRC")?;
            w.string("a compression name")?;
            w.prefixed(8, "chunk records")
        }
        // Message index: channel id, records.
        0x07 => {
            w.skip(2, "a channel id")?;
            w.prefixed(4, "message index records")
        }
        // Chunk index: times, offset, length, message index offsets, index length,
        // compression, sizes.
        0x08 => {
            w.skip(32, "chunk index times and offsets")?;
            w.prefixed(4, "message index offsets")?;
            w.skip(8, "a message index length")?;
            w.string("a compression name")
        }
        // Attachment: log time, create time, name, media type, data.
        0x09 => {
            w.skip(16, "attachment times")?;
            w.string("an attachment name")?;
            w.string("a media type")?;
            w.prefixed(8, "attachment data")
        }
        // Attachment index: offset, length, times, data size, name, media type.
        0x0A => {
            w.skip(40, "attachment index fields")?;
            w.string("an attachment name")?;
            w.string("a media type")
        }
        // Statistics: counts and times, then channel message counts.
        0x0B => {
            w.skip(42, "statistics")?;
            w.prefixed(4, "channel message counts")
        }
        // Metadata: name, entries.
        0x0C => {
            w.string("a metadata name")?;
            w.string_map("metadata")
        }
        // Metadata index: offset, length, name.
        0x0D => {
            w.skip(16, "metadata index fields")?;
            w.string("a metadata name")
        }
        _ => Ok(()),
    }
}
