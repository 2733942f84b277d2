//! `brickplan serve`: the Axum + tokio server. It serves the web app (the
//! bundle in `frontend/dist`, or a page saying how to build it) at `/` and the
//! REST API under `/api/v1` ([`api`]). Requests enter as HTTP; solves run on
//! a bounded worker pool ([`jobs`]); designs, plans, policies and jobs
//! persist in SQLite under the data folder, or in a PostgreSQL database that
//! many servers share ([`db`]), where jobs wait for `brickplan worker`s
//! ([`work`]). Logs go to stderr through `tracing`; Ctrl+C or SIGTERM shut it
//! down gracefully.

pub mod api;
pub mod conn;
pub mod db;
pub mod error;
pub mod eval_queue;
pub mod jobs;
pub mod solves;
pub mod work;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use axum::extract::{DefaultBodyLimit, State};
use axum::http::{header, StatusCode, Uri};
use axum::response::{Html, IntoResponse, Response};
use axum::Router;
use brickplan_shared::brick::Library;
use tokio::sync::watch;
use tower_http::services::ServeDir;
use tower_http::trace::TraceLayer;

use self::db::Db;
use self::error::{ApiError, BODY_LIMIT};
use self::jobs::{Jobs, Pool};

/// How to run the server.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// Address to listen on (port 0: any free port).
    pub addr: SocketAddr,
    /// Folder of the database (created).
    pub data: PathBuf,
    /// A PostgreSQL URL: the shared store and job queue instead of the
    /// SQLite file under `data`.
    pub database: Option<String>,
    /// Folder of the web app bundle (`index.html`, JS, `.wasm`).
    pub web: PathBuf,
    /// Concurrent solves.
    pub workers: usize,
    /// Solves that may wait for a worker.
    pub queue: usize,
    /// Host names answered besides IP addresses and `localhost` (`*`: any).
    pub allow_hosts: Vec<String>,
}

/// What every handler shares.
pub struct AppState {
    /// The brick library.
    pub library: Library,
    /// Storage.
    pub db: Db,
    /// The solver pool.
    pub pool: Pool,
    /// Live jobs.
    pub jobs: Jobs,
    /// Jobs marked interrupted at start-up.
    pub interrupted_at_start: usize,
    /// Flips to `true` on shutdown (ends event streams).
    pub shutdown: watch::Sender<bool>,
    /// Host names answered besides IP addresses and `localhost`.
    pub allow_hosts: Vec<String>,
    web: PathBuf,
}

/// Whether a request's `Host` may be answered: an IP address, `localhost`,
/// or a name on the allow-list (`*`: any). A name that resolves to this
/// server only through someone else's DNS (rebinding) is refused, so a page
/// on another site cannot reach the API through its own name.
pub fn host_allowed(host: &str, allow: &[String]) -> bool {
    let name = match host.strip_prefix('[') {
        // `[::1]:8080`
        Some(rest) => {
            return rest
                .split(']')
                .next()
                .is_some_and(|ip| ip.parse::<std::net::Ipv6Addr>().is_ok())
        }
        None => host.rsplit_once(':').map_or(host, |(n, port)| {
            if port.chars().all(|c| c.is_ascii_digit()) {
                n
            } else {
                host
            }
        }),
    };
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    name.parse::<std::net::IpAddr>().is_ok()
        || name == "localhost"
        || allow
            .iter()
            .any(|a| a == "*" || a.trim_end_matches('.').eq_ignore_ascii_case(&name))
}

/// Refuses requests whose `Host` is not allowed ([`host_allowed`]) with 403.
async fn check_host(
    State(s): State<Arc<AppState>>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_string)
        .or_else(|| req.uri().authority().map(|a| a.to_string()));
    match host {
        Some(h) if !host_allowed(&h, &s.allow_hosts) => {
            let mut e = ApiError::invalid(
                "host not allowed",
                format!("{h:?} is not an address of this server; start it with --allow-host NAME to answer to a name"),
            );
            e.status = StatusCode::FORBIDDEN;
            e.into_response()
        }
        _ => next.run(req).await,
    }
}

/// The router: the API under `/api/v1`, the web app's files elsewhere
/// (`ServeDir`: MIME types, ranges, conditional requests, no path escapes
/// the folder), every request traced (`RUST_LOG=tower_http=debug` shows
/// each; failures log as errors).
pub fn router(state: Arc<AppState>) -> Router {
    let api = api::router()
        .fallback(api_not_found)
        .layer(axum::middleware::map_response(json_errors));
    let missing = Router::new()
        .fallback(web_missing)
        .with_state(state.clone());
    let files = ServeDir::new(&state.web).fallback(missing);
    Router::new()
        .nest("/api/v1", api)
        .fallback_service(files)
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            check_host,
        ))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// Errors that axum answers itself (a path id that is not a number, a bad
/// query, a method the route lacks) get the API's JSON error body too.
async fn json_errors(r: Response) -> Response {
    let status = r.status();
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json") || v.starts_with("text/event-stream"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return r;
    }
    let (mut parts, body) = r.into_parts();
    let text = axum::body::to_bytes(body, 64 * 1024)
        .await
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let error = status.canonical_reason().unwrap_or("error").to_lowercase();
    let body = brickplan_shared::format::doc::ErrorBody::new(error, text).value();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.insert(
        header::CONTENT_TYPE,
        header::HeaderValue::from_static("application/json"),
    );
    Response::from_parts(parts, axum::body::Body::from(body.to_string()))
}

async fn api_not_found(uri: Uri) -> ApiError {
    let mut e = ApiError::invalid("no such endpoint", uri.path().to_string());
    e.status = StatusCode::NOT_FOUND;
    e
}

/// What `ServeDir` does not find: a page saying how to build the web app
/// when its bundle is absent, else 404.
async fn web_missing(State(s): State<Arc<AppState>>, uri: Uri) -> Response {
    if matches!(uri.path(), "/" | "/index.html") {
        return Html(format!(
            "<!doctype html><title>brickplan</title><h1>brickplan</h1>\
             <p>The web app is not built in <code>{}</code>. Build it with \
             <code>frontend/build.sh</code> and reload.</p>\
             <p>The REST API is served under <a href=\"/api/v1/openapi.json\"><code>/api/v1</code></a>.</p>",
            s.web.display()
        ))
        .into_response();
    }
    (StatusCode::NOT_FOUND, "not found").into_response()
}

/// Runs the server until Ctrl+C or SIGTERM; prints the URL on stdout once
/// it listens.
pub fn run(cfg: ServeConfig) -> anyhow::Result<()> {
    init_logging();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    rt.block_on(serve(cfg))
}

/// Logs to stderr, `RUST_LOG` filtering (`info` by default).
pub(crate) fn init_logging() {
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .try_init();
}

/// A database URL without its password, for logs and messages.
pub fn redacted(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let user = &url[scheme + 3..at];
            match user.split_once(':') {
                Some((name, _)) => format!("{}{name}:***{}", &url[..scheme + 3], &url[at..]),
                None => url.to_string(),
            }
        }
        _ => url.to_string(),
    }
}

async fn serve(cfg: ServeConfig) -> anyhow::Result<()> {
    let (db, interrupted, store) = match &cfg.database {
        Some(url) => {
            let db = Db::connect(url)
                .await
                .map_err(|e| anyhow::anyhow!("{}: {e}", redacted(url)))?;
            // Jobs belong to the queue's workers, not to this server: none
            // is interrupted by its start.
            (db, 0, redacted(url))
        }
        None => {
            std::fs::create_dir_all(&cfg.data)
                .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", cfg.data.display()))?;
            let db = Db::open_sqlite(&cfg.data.join("brickplan.sqlite3"))?;
            let interrupted = match &db {
                Db::Sqlite(d) => d.mark_interrupted()?,
                Db::Postgres(_) => 0,
            };
            if interrupted > 0 {
                tracing::warn!(
                    "{interrupted} jobs were running when the server stopped: marked interrupted"
                );
            }
            (db, interrupted, cfg.data.display().to_string())
        }
    };
    let listener = tokio::net::TcpListener::bind(cfg.addr)
        .await
        .map_err(|e| anyhow::anyhow!("{}: cannot listen: {e}", cfg.addr))?;
    let local = listener.local_addr()?;
    let (shutdown, _) = watch::channel(false);
    let state = Arc::new(AppState {
        library: Library::standard(),
        db,
        pool: Pool::new(cfg.workers, cfg.queue),
        jobs: Jobs::default(),
        interrupted_at_start: interrupted,
        shutdown,
        allow_hosts: cfg.allow_hosts.clone(),
        web: cfg.web.clone(),
    });
    // Listening for Ctrl+C and SIGTERM before the URL is printed: a client
    // that starts on the URL may stop the server at once.
    let signalled = shutdown_signal();
    println!("brickplan serving on http://{local}/ (data in {store})");
    tracing::info!(
        "listening on {local}; {} workers, queue {}; web app from {}",
        cfg.workers,
        cfg.queue,
        cfg.web.display()
    );
    let app = router(state.clone());
    let signal_state = state.clone();
    conn::serve(listener, app, async move {
        signalled.await;
        tracing::info!("shutting down");
        signal_state.shutdown.send_replace(true);
    })
    .await;
    Ok(())
}

/// Ctrl+C or SIGTERM, listened for from the moment this is called (the
/// handlers are installed before it returns, so a signal that comes before
/// the future is first polled is not lost).
pub(crate) fn shutdown_signal() -> impl std::future::Future<Output = ()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let term = signal(SignalKind::terminate());
        let int = signal(SignalKind::interrupt());
        async move {
            match (term, int) {
                (Ok(mut term), Ok(mut int)) => {
                    tokio::select! {
                        _ = term.recv() => {},
                        _ = int.recv() => {},
                    }
                }
                _ => {
                    let _ = tokio::signal::ctrl_c().await;
                }
            }
        }
    }
    #[cfg(not(unix))]
    async {
        let _ = tokio::signal::ctrl_c().await;
    }
}

#[cfg(test)]
mod tests {
    use super::{host_allowed, redacted};

    #[test]
    fn database_urls_lose_their_password_in_messages() {
        assert_eq!(
            redacted("postgres://bp:s3cret@db.example:5432/brickplan"),
            "postgres://bp:***@db.example:5432/brickplan"
        );
        assert_eq!(
            redacted("postgres://postgres@127.0.0.1:5432/brickplan"),
            "postgres://postgres@127.0.0.1:5432/brickplan"
        );
        assert_eq!(redacted("host=db user=bp"), "host=db user=bp");
    }

    #[test]
    fn only_addresses_localhost_and_allowed_names_are_answered() {
        let none: Vec<String> = Vec::new();
        for ok in [
            "127.0.0.1:8080",
            "127.0.0.1",
            "localhost:8080",
            "LOCALHOST",
            "[::1]:8080",
            "192.168.1.20:80",
        ] {
            assert!(host_allowed(ok, &none), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "evil.example",
            "localhost.evil.example",
            "[evil]:80",
            "127.0.0.1.evil.example",
        ] {
            assert!(!host_allowed(bad, &none), "{bad}");
        }
        let named = vec!["bricks.example.org".to_string()];
        assert!(host_allowed("Bricks.Example.org:443", &named));
        assert!(!host_allowed("evil.example", &named));
        assert!(host_allowed("evil.example", &["*".to_string()]));
    }
}
