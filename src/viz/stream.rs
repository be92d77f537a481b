//! The recording's stream to browsers, read-only: a gRPC server that speaks the
//! Rerun viewer's `MessageProxyService`, replays everything logged so far to each
//! viewer that connects and then follows the run, and refuses every write.
//!
//! rerun's own server (`GrpcServerSink`) serves the same service but takes writes
//! from anyone who reaches its port: a second recording sent there shows in the
//! browsers that open next, instead of the lesson. Only this process adds data
//! here, through [`ReadOnlyStream::send`]; `WriteMessages` and `WriteTable` answer
//! `PERMISSION_DENIED` and change nothing.

use std::collections::VecDeque;
use std::net::TcpListener;
use std::sync::{Arc, Mutex, PoisonError};

use re_protos::log_msg::v1alpha1::LogMsg as LogMsgProto;
use re_protos::sdk_comms::v1alpha1::message_proxy_service_server::{
    MessageProxyService, MessageProxyServiceServer,
};
use re_protos::sdk_comms::v1alpha1::{
    ReadMessagesRequest, ReadMessagesResponse, ReadTablesRequest, ReadTablesResponse,
    WriteMessagesRequest, WriteMessagesResponse, WriteTableRequest, WriteTableResponse,
};
use rerun::external::re_log_encoding::ToTransport as _;
use rerun::external::re_log_encoding::rrd::Compression;
use rerun::log::{Chunk, LogMsg};
use tokio::sync::mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;

/// What a viewer receives: one message, or the end of the stream with a reason.
type Item = Result<ReadMessagesResponse, tonic::Status>;

/// One kept message and what it costs.
struct Kept {
    msg: LogMsgProto,
    bytes: u64,
    /// A temporal chunk of the recording: the oldest of these go first when the
    /// history is full. Store infos, blueprints and static data always stay, so that
    /// a late viewer still gets the layout and the machine.
    forgettable: bool,
}

/// The history and the viewers following it.
#[derive(Default)]
struct State {
    history: VecDeque<Kept>,
    bytes: u64,
    readers: Vec<mpsc::UnboundedSender<Item>>,
}

/// The shared state behind the service and the sender.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<State>>);

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic elsewhere while holding the lock leaves a consistent history
        // (every change is one push or one pop): go on with it.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The read-only service.
struct Service {
    shared: Shared,
}

#[tonic::async_trait]
impl MessageProxyService for Service {
    async fn write_messages(
        &self,
        _request: tonic::Request<tonic::Streaming<WriteMessagesRequest>>,
    ) -> Result<tonic::Response<WriteMessagesResponse>, tonic::Status> {
        Err(refused())
    }

    type ReadMessagesStream = UnboundedReceiverStream<Item>;

    async fn read_messages(
        &self,
        _request: tonic::Request<ReadMessagesRequest>,
    ) -> Result<tonic::Response<Self::ReadMessagesStream>, tonic::Status> {
        let (tx, rx) = mpsc::unbounded_channel();
        let mut state = self.shared.lock();
        // The history first, then (under the same lock, so that nothing is missed or
        // sent twice) the viewer joins the live readers.
        for kept in &state.history {
            if tx.send(Ok(response(&kept.msg))).is_err() {
                break;
            }
        }
        state.readers.push(tx);
        Ok(tonic::Response::new(UnboundedReceiverStream::new(rx)))
    }

    async fn write_table(
        &self,
        _request: tonic::Request<WriteTableRequest>,
    ) -> Result<tonic::Response<WriteTableResponse>, tonic::Status> {
        Err(refused())
    }

    type ReadTablesStream = tokio_stream::Empty<Result<ReadTablesResponse, tonic::Status>>;

    async fn read_tables(
        &self,
        _request: tonic::Request<ReadTablesRequest>,
    ) -> Result<tonic::Response<Self::ReadTablesStream>, tonic::Status> {
        // vibrogrind serves recordings, no tables.
        Ok(tonic::Response::new(tokio_stream::empty()))
    }
}

fn refused() -> tonic::Status {
    tonic::Status::permission_denied(
        "this vibrogrind stream is read-only: only the run that serves it writes into it",
    )
}

fn response(msg: &LogMsgProto) -> ReadMessagesResponse {
    ReadMessagesResponse {
        log_msg: Some(msg.clone()),
    }
}

/// The running server; it stops when this is dropped.
pub struct ReadOnlyStream {
    shared: Shared,
    history_bytes: u64,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl std::fmt::Debug for ReadOnlyStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadOnlyStream").finish_non_exhaustive()
    }
}

impl ReadOnlyStream {
    /// Serves on `listener` (already bound, so that a taken port was reported by
    /// the caller) on a thread of its own; pages from `allowed_origins` (besides
    /// localhost) may read it. Keeps at most `history_bytes` of temporal data for
    /// viewers that join late.
    pub fn start(
        listener: TcpListener,
        allowed_origins: &[String],
        history_bytes: u64,
    ) -> std::io::Result<Self> {
        listener.set_nonblocking(true)?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let shared = Shared::default();
        let service = MessageProxyServiceServer::new(Service {
            shared: shared.clone(),
        })
        .max_encoding_message_size(usize::MAX);
        // The same origins rerun's server accepts (localhost, rerun.io) and ours.
        let cors = rerun::external::re_grpc_server::cors_layer(allowed_origins);
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("vibrogrind-stream".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
                        return;
                    };
                    let incoming = tonic::transport::server::TcpIncoming::from(listener)
                        .with_nodelay(Some(true));
                    // Errors here end the serving; the run itself goes on.
                    let _ = tonic::transport::Server::builder()
                        .accept_http1(true)
                        .layer(cors)
                        .layer(tonic_web::GrpcWebLayer::new())
                        .add_service(service)
                        .serve_with_incoming_shutdown(incoming, async {
                            stopped.await.ok();
                        })
                        .await;
                });
            })?;
        Ok(Self {
            shared,
            history_bytes,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// Adds a message of this run to the history and sends it to every viewer.
    pub fn send(&self, msg: &LogMsg) {
        let Ok(transport) = msg.to_transport(Compression::LZ4) else {
            return;
        };
        let (bytes, forgettable) = cost(msg);
        let proto = LogMsgProto {
            msg: Some(transport),
        };
        let mut state = self.shared.lock();
        state
            .readers
            .retain(|reader| reader.send(Ok(response(&proto))).is_ok());
        state.bytes += bytes;
        state.history.push_back(Kept {
            msg: proto,
            bytes,
            forgettable,
        });
        while state.bytes > self.history_bytes {
            let Some(oldest) = state.history.iter().position(|k| k.forgettable) else {
                break;
            };
            if let Some(gone) = state.history.remove(oldest) {
                state.bytes -= gone.bytes;
            }
        }
    }
}

/// A message's size in memory and whether it may be forgotten.
fn cost(msg: &LogMsg) -> (u64, bool) {
    match msg {
        LogMsg::ArrowMsg(store, arrow) => {
            let bytes = arrow.batch.get_array_memory_size() as u64;
            let temporal = store.kind() == rerun::StoreKind::Recording
                && Chunk::from_arrow_msg(arrow).is_ok_and(|chunk| !chunk.is_static());
            (bytes, temporal)
        }
        _ => (0, false),
    }
}

impl Drop for ReadOnlyStream {
    fn drop(&mut self) {
        // The viewers' streams end first: the server's graceful stop waits for them.
        self.shared.lock().readers.clear();
        if let Some(stop) = self.stop.take() {
            stop.send(()).ok();
        }
        if let Some(thread) = self.thread.take() {
            thread.join().ok();
        }
    }
}
