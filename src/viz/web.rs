//! The web viewer served from this process, for a browser instead of the native
//! viewer: an HTTP server for the viewer's page and wasm (shipped inside the rerun
//! crate), and a read-only gRPC stream (`viz::stream`) that keeps the recording and
//! streams it, from its start, to every browser that connects. Both bind the address
//! given (loopback unless told otherwise) and serve nothing else: rerun's HTTP server
//! answers only its fixed list of viewer files and 404 for any other path, and the
//! stream refuses every write.

use std::net::{IpAddr, Ipv4Addr, TcpListener};
use std::sync::Arc;
use std::time::Duration;

use re_web_viewer_server::{WebViewerServer, WebViewerServerPort};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use thiserror::Error;

use super::stream::ReadOnlyStream;

/// The web page's default port; the stream is served on the next one.
pub const DEFAULT_PORT: u16 = 9090;

/// The recording history the stream keeps for browsers that join late (a compare
/// recording takes at most 10 MB per simulated second, a test says); past this limit
/// it forgets the oldest data (never the layout, the static bodies and styles), so
/// that a browser joining late misses the start of a very long run, while browsers
/// already watching miss nothing.
pub const HISTORY_BYTES: u64 = 1 << 30;

/// Where the web viewer is served.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WebOptions {
    /// The address both servers bind.
    pub bind: IpAddr,
    /// The web page's port; the stream uses `port + 1`.
    pub port: u16,
}

impl Default for WebOptions {
    fn default() -> Self {
        Self {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: DEFAULT_PORT,
        }
    }
}

impl WebOptions {
    /// The port of the gRPC stream.
    pub fn stream_port(&self) -> Result<u16, WebError> {
        self.port
            .checked_add(1)
            .ok_or(WebError::NoStreamPort(self.port))
    }

    /// Whether only this machine can connect.
    pub fn is_loopback(&self) -> bool {
        self.bind.is_loopback()
    }
}

#[derive(Debug, Error)]
pub enum WebError {
    #[error("port {port} on {bind} is in use (choose another with --port)")]
    PortInUse { bind: IpAddr, port: u16 },
    #[error("cannot listen on {bind} port {port}: {cause} (see --bind and --port)")]
    Listen {
        bind: IpAddr,
        port: u16,
        cause: std::io::Error,
    },
    #[error("--port {0} leaves no port for the stream (it uses the next one)")]
    NoStreamPort(u16),
    #[error("cannot start the web viewer: {0}")]
    Viewer(String),
}

/// The two servers; they stop when this is dropped.
pub struct WebServer {
    stream: Arc<ReadOnlyStream>,
    _page: WebViewerServer,
    url: String,
}

impl std::fmt::Debug for WebServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebServer").field("url", &self.url).finish()
    }
}

impl WebServer {
    /// Starts both servers on `opts`, or says which port is taken.
    pub fn start(opts: &WebOptions) -> Result<Self, WebError> {
        let stream_port = opts.stream_port()?;
        // The page's port is tried first: rerun's HTTP server says only "cannot bind".
        free(opts.bind, opts.port)?;
        let listener = listen(opts.bind, stream_port)?;
        let bind = opts.bind.to_string();
        let page = WebViewerServer::new(&bind, WebViewerServerPort(opts.port))
            .map_err(|e| WebError::Viewer(e.to_string()))?;
        // The stream accepts pages from localhost by default; a page opened at this
        // machine's network address comes from another origin.
        let cors_allowed_origins = if opts.is_loopback() {
            Vec::new()
        } else {
            vec![format!("http://*:{}", opts.port)]
        };
        // The socket listens already: a browser (or a test) opening the URL at once
        // is queued, not refused.
        let stream = ReadOnlyStream::start(listener, &cors_allowed_origins, HISTORY_BYTES)
            .map_err(|e| WebError::Viewer(format!("cannot start the stream: {e}")))?;
        let host = host(opts.bind);
        let stream_url = format!("rerun+http://{host}:{stream_port}/proxy");
        let url = format!("http://{host}:{}/?url={}", opts.port, encode(&stream_url));
        Ok(Self {
            stream: Arc::new(stream),
            _page: page,
            url,
        })
    }

    /// The page to open: the viewer, connected to the stream.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// A sink into the stream. The stream outlives the recording stream that owns
    /// this sink, so that browsers can still scrub a finished run.
    pub fn sink(&self) -> Box<dyn LogSink> {
        Box::new(Shared(Arc::clone(&self.stream)))
    }
}

/// The stream behind an `Arc`, as a sink.
struct Shared(Arc<ReadOnlyStream>);

impl LogSink for Shared {
    fn send(&self, msg: LogMsg) {
        self.0.send(&msg);
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        // `send` hands each message to the history and the viewers' queues at once.
        Ok(())
    }
}

fn free(bind: IpAddr, port: u16) -> Result<(), WebError> {
    listen(bind, port).map(drop)
}

fn listen(bind: IpAddr, port: u16) -> Result<TcpListener, WebError> {
    TcpListener::bind((bind, port)).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AddrInUse {
            WebError::PortInUse { bind, port }
        } else {
            WebError::Listen {
                bind,
                port,
                cause: e,
            }
        }
    })
}

/// The host name for the URLs: the bound address, or for an unspecified one
/// (0.0.0.0) this machine's address on its default route, which other machines can
/// reach (the page passes the stream's URL on to the browser, so it must not say
/// 127.0.0.1 to a student's laptop).
pub fn host(bind: IpAddr) -> String {
    let ip = if bind.is_unspecified() {
        std::net::UdpSocket::bind((bind, 0))
            // A UDP connect sends nothing; it only asks the routing table.
            .and_then(|s| s.connect(("192.0.2.1", 9)).and_then(|()| s.local_addr()))
            .map_or(IpAddr::V4(Ipv4Addr::LOCALHOST), |a| a.ip())
    } else {
        bind
    };
    match ip {
        IpAddr::V4(v4) => v4.to_string(),
        IpAddr::V6(v6) => format!("[{v6}]"),
    }
}

/// Percent-encoding of everything but letters and digits, as the viewer expects its
/// `url` argument.
fn encode(text: &str) -> String {
    text.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() {
                char::from(b).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_url_is_encoded_as_the_viewer_expects() {
        assert_eq!(
            encode("rerun+http://127.0.0.1:9091/proxy"),
            "rerun%2Bhttp%3A%2F%2F127%2E0%2E0%2E1%3A9091%2Fproxy"
        );
    }

    #[test]
    fn the_default_binds_loopback_only() {
        let opts = WebOptions::default();
        assert!(opts.is_loopback());
        assert_eq!(opts.stream_port().unwrap(), DEFAULT_PORT + 1);
        assert!(matches!(
            WebOptions {
                port: u16::MAX,
                ..opts
            }
            .stream_port(),
            Err(WebError::NoStreamPort(_))
        ));
    }
}
