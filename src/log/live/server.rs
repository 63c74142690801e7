//! The live view's server: [`LiveServer`] and its threads.

use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::CloseFrame;
use tungstenite::{Bytes, Message, WebSocket};

use super::{LiveChannel, LiveStats};

/// The WebSocket subprotocol the server speaks (and requires).
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Messages a client's queue holds (about 0.25 s of a paper-arm run at
/// 10 kHz, 11 messages a tick); a client further behind loses messages.
const CLIENT_QUEUE: usize = 32_768;
/// How long a client's thread waits for the client's requests before it
/// looks at its queue again (the latency of the stream, at most).
const POLL: Duration = Duration::from_millis(2);
/// How long the accept thread sleeps when no connection is waiting.
const ACCEPT_POLL: Duration = Duration::from_millis(10);
/// How long a handshake, or a write to a client that does not read, may
/// take before the client is disconnected.
const IO_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a closing client's thread waits for the client's close reply.
const CLOSE_WAIT: Duration = Duration::from_secs(1);

/// Errors of starting the live view.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The address is not `HOST:PORT`, or names no address.
    #[error("live view address {addr:?}: {reason} (expected HOST:PORT, e.g. 127.0.0.1:8765)")]
    BadAddress {
        /// The address as given.
        addr: String,
        /// Why it is refused.
        reason: String,
    },
    /// Another program listens on the address.
    #[error(
        "live view address {addr} is in use (another zfd or Foxglove server? choose another port)"
    )]
    AddressInUse {
        /// The address.
        addr: SocketAddr,
    },
    /// Listening on the address failed otherwise (e.g. an address of no
    /// interface of this machine, or a privileged port).
    #[error("live view address {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// The server's thread could not be started.
    #[error("live view: cannot start its thread: {0}")]
    Thread(#[source] io::Error),
}

/// A message on its way to the clients (the payload shared by all).
#[derive(Clone)]
struct Item {
    channel: usize,
    log_time: u64,
    payload: Arc<[u8]>,
}

/// A connected client, as [`LiveServer::send`] sees it.
struct Client {
    id: u64,
    tx: SyncSender<Item>,
    /// Per channel: the client's subscription id + 1, 0 if not subscribed.
    subs: Arc<[AtomicU64]>,
}

/// What the server's threads share.
struct Shared {
    server_info: String,
    advertise: String,
    channels: usize,
    clients: Mutex<Vec<Client>>,
    /// `clients.len()`, read without the lock.
    connected: AtomicUsize,
    /// The last message of each latched channel.
    latched: Mutex<Vec<Option<Item>>>,
    stop: AtomicBool,
    next_id: AtomicU64,
    served: AtomicU64,
    sent: AtomicU64,
    dropped: AtomicU64,
}

impl Shared {
    fn clients(&self) -> MutexGuard<'_, Vec<Client>> {
        self.clients.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn latched(&self) -> MutexGuard<'_, Vec<Option<Item>>> {
        self.latched.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// A Foxglove WebSocket server of a fixed set of channels (see the
/// module's documentation). Dropping it, like [`close`](Self::close),
/// sends each client what is queued for it, closes the connections and
/// joins the threads.
pub struct LiveServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    accept: Mutex<Option<JoinHandle<Vec<JoinHandle<()>>>>>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .field("clients", &self.clients())
            .finish_non_exhaustive()
    }
}

/// `addr` as one socket address: `HOST:PORT` with an IP address or a name
/// (`localhost:8765`); the first address a name resolves to.
pub fn parse_addr(addr: &str) -> Result<SocketAddr, LiveError> {
    let bad = |reason: String| LiveError::BadAddress {
        addr: addr.to_string(),
        reason,
    };
    if let Ok(a) = addr.parse::<SocketAddr>() {
        return Ok(a);
    }
    match addr.rsplit_once(':') {
        None => return Err(bad("no port".into())),
        Some(("", _)) => return Err(bad("no host".into())),
        Some((_, p)) if p.parse::<u16>().is_err() => {
            return Err(bad(format!(
                "the port {p:?} is not a number from 0 to 65535"
            )))
        }
        Some(_) => {}
    }
    let mut addrs = addr.to_socket_addrs().map_err(|e| bad(e.to_string()))?;
    addrs
        .next()
        .ok_or_else(|| bad("the name has no address".into()))
}

impl LiveServer {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free port, see
    /// [`local_addr`](Self::local_addr)) and serves `channels`, whose index
    /// is the `channel` of [`send`](Self::send). Returns once it listens.
    ///
    /// Errors: [`LiveError::BadAddress`], [`LiveError::AddressInUse`],
    /// [`LiveError::Bind`], [`LiveError::Thread`].
    pub fn start(addr: &str, channels: &[LiveChannel]) -> Result<Self, LiveError> {
        let sock = parse_addr(addr)?;
        let listener = TcpListener::bind(sock).map_err(|source| match source.kind() {
            io::ErrorKind::AddrInUse => LiveError::AddressInUse { addr: sock },
            _ => LiveError::Bind { addr: sock, source },
        })?;
        let local = listener
            .local_addr()
            .and_then(|a| listener.set_nonblocking(true).map(|()| a))
            .map_err(|source| LiveError::Bind { addr: sock, source })?;
        let shared = Arc::new(Shared {
            server_info: server_info(),
            advertise: advertise(channels),
            channels: channels.len(),
            clients: Mutex::new(Vec::new()),
            connected: AtomicUsize::new(0),
            latched: Mutex::new(vec![None; channels.len()]),
            stop: AtomicBool::new(false),
            next_id: AtomicU64::new(0),
            served: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        });
        let sh = Arc::clone(&shared);
        let accept = std::thread::Builder::new()
            .name("zfd-live-accept".into())
            .spawn(move || accept_loop(&sh, &listener))
            .map_err(LiveError::Thread)?;
        Ok(Self {
            shared,
            addr: local,
            accept: Mutex::new(Some(accept)),
        })
    }

    /// The address the server listens on (with the port it picked for
    /// port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Sends a message of channel `channel` (an index into the channels
    /// given to [`start`](Self::start); others are ignored) with log time
    /// `log_time_ns` to every client subscribed to it. Never waits: a
    /// client whose queue is full loses it ([`dropped`](Self::dropped)).
    pub fn send(&self, channel: usize, log_time_ns: u64, payload: &[u8]) {
        if self.shared.connected.load(Ordering::Relaxed) == 0 {
            return;
        }
        let mut item: Option<Item> = None;
        for c in self.shared.clients().iter() {
            if c.subs
                .get(channel)
                .is_none_or(|s| s.load(Ordering::Relaxed) == 0)
            {
                continue;
            }
            let it = item
                .get_or_insert_with(|| Item {
                    channel,
                    log_time: log_time_ns,
                    payload: Arc::from(payload),
                })
                .clone();
            match c.tx.try_send(it) {
                Ok(()) => self.shared.sent.fetch_add(1, Ordering::Relaxed),
                Err(TrySendError::Full(_)) => self.shared.dropped.fetch_add(1, Ordering::Relaxed),
                Err(TrySendError::Disconnected(_)) => 0,
            };
        }
    }

    /// Sends a message like [`send`](Self::send) and keeps it: each client
    /// that subscribes to `channel` later gets it first (for a channel of
    /// one message, such as the robot description at t = 0).
    pub fn latch(&self, channel: usize, log_time_ns: u64, payload: &[u8]) {
        if let Some(slot) = self.shared.latched().get_mut(channel) {
            *slot = Some(Item {
                channel,
                log_time: log_time_ns,
                payload: Arc::from(payload),
            });
        }
        self.send(channel, log_time_ns, payload);
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.shared.connected.load(Ordering::Relaxed)
    }

    /// Messages lost so far because a client's queue was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Waits until at least one client is connected, at most `timeout`;
    /// whether one is.
    pub fn wait_for_client(&self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while self.clients() == 0 {
            if Instant::now() >= end {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        true
    }

    /// Stops accepting, sends each client what is queued for it, closes
    /// the connections (WebSocket close, code 1000) and joins the threads.
    /// Idempotent: the stats stay those of the first close.
    pub fn close(&self) -> LiveStats {
        self.shutdown();
        LiveStats {
            clients: self.shared.served.load(Ordering::Relaxed),
            sent: self.shared.sent.load(Ordering::Relaxed),
            dropped: self.shared.dropped.load(Ordering::Relaxed),
        }
    }

    fn shutdown(&self) {
        let taken = self.accept.lock().map(|mut a| a.take());
        let Ok(Some(accept)) = taken else {
            return;
        };
        self.shared.stop.store(true, Ordering::SeqCst);
        let clients = accept.join().unwrap_or_default();
        // dropping the queues' senders tells each client thread to finish
        self.shared.clients().clear();
        self.shared.connected.store(0, Ordering::Relaxed);
        for c in clients {
            let _ = c.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The `serverInfo` message.
fn server_info() -> String {
    serde_json::json!({
        "op": "serverInfo",
        "name": concat!("zfd ", env!("CARGO_PKG_VERSION")),
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {},
    })
    .to_string()
}

/// Whether the protocol sends schemas of `encoding` base64-encoded.
fn binary_schema(encoding: &str) -> bool {
    matches!(encoding, "protobuf" | "flatbuffer")
}

/// The `advertise` message of `channels` (channel id = index).
fn advertise(channels: &[LiveChannel]) -> String {
    let list: Vec<serde_json::Value> = channels
        .iter()
        .enumerate()
        .map(|(id, c)| {
            let schema = if binary_schema(&c.schema_encoding) {
                data_encoding::BASE64.encode(&c.schema)
            } else {
                String::from_utf8_lossy(&c.schema).into_owned()
            };
            serde_json::json!({
                "id": id,
                "topic": c.topic,
                "encoding": c.message_encoding,
                "schemaName": c.schema_name,
                "schemaEncoding": c.schema_encoding,
                "schema": schema,
            })
        })
        .collect();
    serde_json::json!({"op": "advertise", "channels": list}).to_string()
}

/// The accept thread: starts a thread per connection until the server
/// stops; returns their handles.
fn accept_loop(shared: &Arc<Shared>, listener: &TcpListener) -> Vec<JoinHandle<()>> {
    let mut threads: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, _)) => {
                let sh = Arc::clone(shared);
                let spawned = std::thread::Builder::new()
                    .name("zfd-live-client".into())
                    .spawn(move || serve_client(&sh, stream));
                if let Ok(t) = spawned {
                    threads.push(t);
                }
                threads.retain(|t| !t.is_finished());
            }
            Err(_) => std::thread::sleep(ACCEPT_POLL),
        }
    }
    threads
}

/// The handshake's callback: the client must offer the subprotocol, which
/// the response selects.
#[allow(clippy::result_large_err)] // tungstenite's signature
fn select_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        let mut e = ErrorResponse::new(Some(format!(
            "this server speaks the WebSocket subprotocol {SUBPROTOCOL} only"
        )));
        *e.status_mut() = StatusCode::BAD_REQUEST;
        return Err(e);
    }
    resp.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    Ok(resp)
}

/// A client's thread: handshake, `serverInfo` and `advertise`, then its
/// frames and requests until it leaves or the server stops.
fn serve_client(shared: &Shared, stream: TcpStream) {
    let _ = stream.set_nodelay(true);
    if stream.set_read_timeout(Some(IO_TIMEOUT)).is_err()
        || stream.set_write_timeout(Some(IO_TIMEOUT)).is_err()
    {
        return;
    }
    let Ok(mut ws) = tungstenite::accept_hdr(stream, select_subprotocol) else {
        return;
    };
    let (tx, rx) = mpsc::sync_channel(CLIENT_QUEUE);
    let subs: Arc<[AtomicU64]> = (0..shared.channels).map(|_| AtomicU64::new(0)).collect();
    let id = shared.next_id.fetch_add(1, Ordering::Relaxed);
    let hello = ws
        .send(Message::text(shared.server_info.clone()))
        .and_then(|()| ws.send(Message::text(shared.advertise.clone())));
    if hello.is_err() || ws.get_ref().set_read_timeout(Some(POLL)).is_err() {
        return;
    }
    {
        let mut clients = shared.clients();
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        clients.push(Client {
            id,
            tx,
            subs: Arc::clone(&subs),
        });
        shared.connected.store(clients.len(), Ordering::Relaxed);
    }
    shared.served.fetch_add(1, Ordering::Relaxed);
    let mut conn = Connection { ws, subs, shared };
    let closing = conn.run(&rx);
    if closing {
        conn.close();
    }
    let mut clients = shared.clients();
    clients.retain(|c| c.id != id);
    shared.connected.store(clients.len(), Ordering::Relaxed);
}

/// A client's connection, on its thread.
struct Connection<'a> {
    ws: WebSocket<TcpStream>,
    subs: Arc<[AtomicU64]>,
    shared: &'a Shared,
}

/// Whether an I/O error is a read timeout (nothing to read yet).
fn is_timeout(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(e)
        if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut))
}

impl Connection<'_> {
    /// Writes the queued frames and handles the client's requests until
    /// the client leaves (`false`) or the server stops (`true`: the
    /// connection is to be closed).
    fn run(&mut self, rx: &Receiver<Item>) -> bool {
        loop {
            let mut wrote = false;
            loop {
                match rx.try_recv() {
                    Ok(item) => {
                        if !self.write(&item) {
                            return false;
                        }
                        wrote = true;
                    }
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        return self.ws.flush().is_ok();
                    }
                }
            }
            if wrote && self.ws.flush().is_err() {
                return false;
            }
            match self.ws.read() {
                Ok(Message::Text(t)) => self.request(t.as_str()),
                Ok(Message::Close(_)) => {
                    // tungstenite queued the reply: send it
                    let _ = self.ws.flush();
                    return false;
                }
                Ok(_) => {}
                Err(e) if is_timeout(&e) => {}
                Err(_) => return false,
            }
        }
    }

    /// Writes `item` as a `messageData` frame (if the client still
    /// subscribes to its channel); `false` if the connection failed.
    fn write(&mut self, item: &Item) -> bool {
        let sub = self.subs[item.channel].load(Ordering::Relaxed);
        if sub == 0 {
            return true;
        }
        let mut frame = Vec::with_capacity(13 + item.payload.len());
        frame.push(0x01);
        frame.extend_from_slice(&((sub - 1) as u32).to_le_bytes());
        frame.extend_from_slice(&item.log_time.to_le_bytes());
        frame.extend_from_slice(&item.payload);
        // an error, a write timeout included (the client has not read for
        // IO_TIMEOUT), ends the connection
        self.ws.write(Message::Binary(Bytes::from(frame))).is_ok()
    }

    /// A request of the client: `subscribe` and `unsubscribe` are served,
    /// anything else (other operations, malformed JSON) ignored.
    fn request(&mut self, text: &str) {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
            return;
        };
        let list = |key: &str| v.get(key).and_then(|x| x.as_array()).cloned();
        match v.get("op").and_then(|o| o.as_str()) {
            Some("subscribe") => {
                for s in list("subscriptions").unwrap_or_default() {
                    let sub = s.get("id").and_then(|x| x.as_u64());
                    let ch = s.get("channelId").and_then(|x| x.as_u64());
                    if let (Some(sub), Some(ch)) = (sub, ch) {
                        self.subscribe(ch, sub);
                    }
                }
            }
            Some("unsubscribe") => {
                for sub in list("subscriptionIds").unwrap_or_default() {
                    if let Some(sub) = sub.as_u64() {
                        for s in self.subs.iter() {
                            let _ = s.compare_exchange(
                                sub + 1,
                                0,
                                Ordering::Relaxed,
                                Ordering::Relaxed,
                            );
                        }
                    }
                }
            }
            _ => {}
        }
    }

    /// Subscribes channel `ch` as subscription `sub` (ids beyond `u32` and
    /// unknown channels ignored); sends its latched message, if any.
    fn subscribe(&mut self, ch: u64, sub: u64) {
        let (Ok(ch), Ok(_)) = (usize::try_from(ch), u32::try_from(sub)) else {
            return;
        };
        let Some(slot) = self.subs.get(ch) else {
            return;
        };
        slot.store(sub + 1, Ordering::Relaxed);
        let latched = self.shared.latched().get(ch).cloned().flatten();
        if let Some(item) = latched {
            let _ = self.write(&item) && self.ws.flush().is_ok();
        }
    }

    /// Closes the connection (code 1000) and waits a little for the
    /// client's reply.
    fn close(&mut self) {
        let frame = CloseFrame {
            code: CloseCode::Normal,
            reason: "the run has ended".into(),
        };
        if self.ws.close(Some(frame)).is_err() {
            return;
        }
        let end = Instant::now() + CLOSE_WAIT;
        while Instant::now() < end {
            match self.ws.read() {
                Ok(_) => {}
                Err(e) if is_timeout(&e) => {
                    let _ = self.ws.flush();
                }
                Err(_) => return,
            }
        }
    }
}
