//! `brickplan serve` and `brickplan worker`: the REST API and the shared queue's workers.

use super::*;

#[derive(Debug, Args)]
pub(super) struct ServeArgs {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub(super) addr: std::net::SocketAddr,
    /// Data folder (the SQLite database; created).
    #[arg(long, default_value = "brickplan-data", value_name = "DIR")]
    pub(super) data: PathBuf,
    /// A PostgreSQL database (`postgres://user:password@host:port/name`)
    /// shared by any number of servers, in place of the SQLite file under
    /// `--data`; jobs then run on `brickplan worker`s.
    #[arg(long, env = "BRICKPLAN_DATABASE", value_name = "URL")]
    pub(super) database: Option<String>,
    /// Folder of the web app bundle.
    #[arg(long, default_value = "frontend/dist", value_name = "DIR")]
    pub(super) web: PathBuf,
    /// Concurrent solves (default: all cores).
    #[arg(long)]
    pub(super) workers: Option<usize>,
    /// A host name the server answers to besides IP addresses and
    /// `localhost` (repeatable; `*` for any). Other `Host` headers get 403,
    /// which stops DNS rebinding.
    #[arg(long = "allow-host", value_name = "HOST")]
    pub(super) allow_hosts: Vec<String>,
    /// Solves that may wait for a worker before requests get 503.
    #[arg(long, default_value_t = 128)]
    pub(super) queue: usize,
}

#[derive(Debug, Args)]
pub(super) struct WorkerArgs {
    /// The PostgreSQL database the servers use (`postgres://…`).
    #[arg(long, env = "BRICKPLAN_DATABASE", value_name = "URL")]
    pub(super) database: String,
    /// Jobs run at once (default: all cores).
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// Seconds a job's lease lasts: a job whose worker stops renewing it
    /// (died, cut off) is taken by another worker after this long.
    #[arg(long, default_value_t = crate::server::work::LEASE.as_secs_f64(), value_name = "SECONDS")]
    pub(super) lease_seconds: f64,
    /// The worker's name in the jobs it takes (default: host:pid).
    #[arg(long)]
    pub(super) name: Option<String>,
}

pub(super) fn serve(a: ServeArgs) -> Result<i32, VerbError> {
    let workers = match a.workers {
        Some(n) => io::at_least_one(n, "--workers")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if let Some(url) = &a.database {
        database_url(url, "--database")?;
    }
    crate::server::run(crate::server::ServeConfig {
        addr: a.addr,
        data: a.data,
        database: a.database,
        web: a.web,
        workers,
        queue: a.queue,
        allow_hosts: a.allow_hosts,
    })
    .map_err(|e| InputError(format!("serve: {e:#}")))?;
    Ok(0)
}

pub(super) fn worker(a: WorkerArgs) -> Result<i32, VerbError> {
    database_url(&a.database, "--database")?;
    let threads = match a.threads {
        Some(n) => io::at_least_one(n, "--threads")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if !(a.lease_seconds >= 1.0 && a.lease_seconds <= 3600.0) {
        return Err(InputError(format!(
            "--lease-seconds: expected 1 to 3600, got {}",
            a.lease_seconds
        ))
        .into());
    }
    crate::server::work::run_worker(crate::server::work::WorkerConfig {
        database: a.database,
        threads,
        lease: std::time::Duration::from_secs_f64(a.lease_seconds),
        name: a.name.unwrap_or_else(crate::server::work::default_name),
    })
    .map_err(|e| InputError(format!("worker: {e:#}")))?;
    Ok(0)
}
