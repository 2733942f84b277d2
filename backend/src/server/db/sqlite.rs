//! The embedded store: one SQLite file under the data folder, WAL journal,
//! schema versions in `PRAGMA user_version` (the migrations run in order
//! at start-up).

use std::path::Path;
use std::sync::Mutex;

use brickplan_shared::format::doc::{Design, JobDoc, JobKind, JobStatus, ShapeDoc};
use rusqlite::types::Type;
use rusqlite::{params, Connection, OptionalExtension};
use serde_json::Value;

use super::{
    json_text, migration, now, same_build, Dialect, JobEnd, NewPolicy, PolicySummary, ResultOf,
    StoredPlan, MIGRATIONS,
};

/// The SQLite store.
pub struct Sqlite {
    conn: Mutex<Connection>,
}

/// Column `col`'s JSON text as `T`; a row whose text does not parse (written
/// by hand, or damaged) is a conversion error naming the column, not a
/// silent `null`.
fn json_col<T: serde::de::DeserializeOwned>(
    r: &rusqlite::Row<'_>,
    col: usize,
) -> rusqlite::Result<T> {
    let text: String = r.get(col)?;
    serde_json::from_str(&text).map_err(|e| damaged(r, col, e))
}

/// A stored value that does not read back: the column by name, and why.
fn damaged(r: &rusqlite::Row<'_>, col: usize, why: impl std::fmt::Display) -> rusqlite::Error {
    let name = r.as_ref().column_name(col).unwrap_or("?").to_string();
    rusqlite::Error::FromSqlConversionFailure(
        col,
        Type::Text,
        format!("damaged column {name}: {why}").into(),
    )
}

/// An optional JSON column.
fn json_opt<T: serde::de::DeserializeOwned>(
    r: &rusqlite::Row<'_>,
    col: usize,
) -> rusqlite::Result<Option<T>> {
    match r.get::<_, Option<String>>(col)? {
        None => Ok(None),
        Some(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| damaged(r, col, e)),
    }
}

/// The rows of a list that read; a row that does not (damaged) is left out
/// with a warning instead of failing the whole list.
fn readable<T>(what: &str, rows: impl Iterator<Item = rusqlite::Result<T>>) -> Vec<T> {
    rows.filter_map(|r| match r {
        Ok(t) => Some(t),
        Err(e) => {
            tracing::warn!("a stored {what} does not read and is left out of the list: {e}");
            None
        }
    })
    .collect()
}

impl Sqlite {
    /// Opens (or creates) the database at `path` and migrates it.
    pub fn open(path: &Path) -> rusqlite::Result<Sqlite> {
        let conn = Connection::open(path)?;
        // A damaged file is refused at start, before anything is written to
        // it, rather than failing requests one by one.
        let damaged = |why: String| {
            rusqlite::Error::SqliteFailure(
                rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_CORRUPT),
                Some(format!(
                    "{}: the database is damaged ({why}); restore it from a backup or move it aside",
                    path.display()
                )),
            )
        };
        let problems: Vec<String> = conn
            .prepare("PRAGMA quick_check")
            .and_then(|mut st| {
                st.query_map([], |r| r.get::<_, String>(0))?
                    .collect::<rusqlite::Result<_>>()
            })
            .map_err(|e| damaged(e.to_string()))?;
        if problems.first().map(String::as_str) != Some("ok") {
            return Err(damaged(
                problems
                    .iter()
                    .take(3)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("; "),
            ));
        }
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let version: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
        for (i, m) in MIGRATIONS.iter().enumerate().skip(version.max(0) as usize) {
            let tx = conn.unchecked_transaction()?;
            tx.execute_batch(&migration(m, Dialect::Sqlite))?;
            tx.pragma_update(None, "user_version", (i + 1) as i64)?;
            tx.commit()?;
        }
        Ok(Sqlite {
            conn: Mutex::new(conn),
        })
    }

    fn with<T>(&self, f: impl FnOnce(&Connection) -> rusqlite::Result<T>) -> rusqlite::Result<T> {
        // A panic while holding the lock leaves the connection usable.
        let conn = self.conn.lock().unwrap_or_else(|e| e.into_inner());
        f(&conn)
    }

    /// Jobs that were queued or running when the server stopped are marked
    /// `interrupted`; returns how many.
    pub fn mark_interrupted(&self) -> rusqlite::Result<usize> {
        let error = json_text(&brickplan_shared::format::doc::ErrorBody::new(
            "interrupted",
            "the server stopped while the job was queued or running",
        ));
        self.with(|c| {
            c.execute(
                "UPDATE jobs SET status = 'interrupted', error = ?1, updated = ?2
                 WHERE status IN ('queued', 'running')",
                params![error, now()],
            )
        })
    }

    /// Stores a design; returns it.
    pub fn create_design(
        &self,
        name: &str,
        shape: &ShapeDoc,
        notes: &str,
    ) -> rusqlite::Result<Option<Design>> {
        let t = now();
        let id = self.with(|c| {
            c.execute(
                "INSERT INTO designs (name, shape, notes, created, updated) VALUES (?1, ?2, ?3, ?4, ?4)",
                params![name, json_text(shape), notes, t],
            )?;
            Ok(c.last_insert_rowid())
        })?;
        self.design(id)
    }

    /// One design, with its shape.
    pub fn design(&self, id: i64) -> rusqlite::Result<Option<Design>> {
        self.with(|c| {
            c.query_row(
                "SELECT id, name, shape, notes, created, updated FROM designs WHERE id = ?1",
                [id],
                |r| {
                    Ok(Design {
                        id: r.get(0)?,
                        name: r.get(1)?,
                        shape: Some(json_col(r, 2)?),
                        notes: r.get(3)?,
                        created: r.get(4)?,
                        updated: r.get(5)?,
                    })
                },
            )
            .optional()
        })
    }

    /// Every design, without shapes, oldest first.
    pub fn designs(&self) -> rusqlite::Result<Vec<Design>> {
        self.with(|c| {
            let mut st =
                c.prepare("SELECT id, name, notes, created, updated FROM designs ORDER BY id")?;
            let rows = st.query_map([], |r| {
                Ok(Design {
                    id: r.get(0)?,
                    name: r.get(1)?,
                    shape: None,
                    notes: r.get(2)?,
                    created: r.get(3)?,
                    updated: r.get(4)?,
                })
            })?;
            Ok(readable("design", rows))
        })
    }

    /// Updates the given fields of a design; `false` when it does not exist.
    pub fn update_design(
        &self,
        id: i64,
        name: Option<&str>,
        shape: Option<&ShapeDoc>,
        notes: Option<&str>,
    ) -> rusqlite::Result<bool> {
        let shape = shape.map(json_text);
        self.with(|c| {
            let tx = c.unchecked_transaction()?;
            let old: Option<String> = tx
                .query_row("SELECT shape FROM designs WHERE id = ?1", [id], |r| {
                    r.get(0)
                })
                .optional()?;
            if old.is_none() {
                return Ok(false);
            }
            tx.execute(
                "UPDATE designs SET name = COALESCE(?2, name), shape = COALESCE(?3, shape),
                 notes = COALESCE(?4, notes), updated = ?5 WHERE id = ?1",
                params![id, name, shape, notes, now()],
            )?;
            // The plans stored with the old shape do not build a new one
            // (a new name or paint leaves what they build as it was).
            let same = match (&shape, &old) {
                (Some(new), Some(old)) => same_build(new, old),
                _ => true,
            };
            if !same {
                tx.execute("DELETE FROM plans WHERE design_id = ?1", [id])?;
            }
            tx.commit()?;
            Ok(true)
        })
    }

    /// Deletes a design and its plans; `false` when it does not exist.
    pub fn delete_design(&self, id: i64) -> rusqlite::Result<bool> {
        self.with(|c| Ok(c.execute("DELETE FROM designs WHERE id = ?1", [id])? > 0))
    }

    /// Stores a plan of a design; returns it.
    pub fn create_plan(&self, design: i64, plan: &Value) -> rusqlite::Result<StoredPlan> {
        let t = now();
        let id = self.with(|c| {
            c.execute(
                "INSERT INTO plans (design_id, plan, created) VALUES (?1, ?2, ?3)",
                params![design, plan.to_string(), t],
            )?;
            Ok(c.last_insert_rowid())
        })?;
        Ok(StoredPlan {
            id,
            design_id: design,
            created: t,
            plan: plan.clone(),
        })
    }

    /// The plans of a design, oldest first.
    pub fn plans(&self, design: i64) -> rusqlite::Result<Vec<StoredPlan>> {
        self.with(|c| {
            let mut st =
                c.prepare("SELECT id, plan, created FROM plans WHERE design_id = ?1 ORDER BY id")?;
            let rows = st.query_map([design], |r| {
                Ok(StoredPlan {
                    id: r.get(0)?,
                    design_id: design,
                    plan: json_col(r, 1)?,
                    created: r.get(2)?,
                })
            })?;
            Ok(readable("plan", rows))
        })
    }

    /// One plan of a design.
    pub fn plan(&self, design: i64, id: i64) -> rusqlite::Result<Option<Value>> {
        self.with(|c| {
            c.query_row(
                "SELECT plan FROM plans WHERE design_id = ?1 AND id = ?2",
                [design, id],
                |r| json_col(r, 0),
            )
            .optional()
        })
    }

    /// Every policy, newest first, without its weights.
    pub fn policies(&self) -> rusqlite::Result<Vec<PolicySummary>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT id, job_id, shape, mask, trained_steps, builds, created FROM policies ORDER BY id DESC",
            )?;
            let rows = st.query_map([], |r| {
                Ok(PolicySummary {
                    id: r.get(0)?,
                    job_id: r.get(1)?,
                    shape: r.get(2)?,
                    mask: r.get(3)?,
                    trained_steps: r.get(4)?,
                    builds: r.get(5)?,
                    created: r.get(6)?,
                })
            })?;
            Ok(readable("policy", rows))
        })
    }

    /// One policy's document.
    pub fn policy(&self, id: i64) -> rusqlite::Result<Option<Value>> {
        self.with(|c| {
            c.query_row("SELECT doc FROM policies WHERE id = ?1", [id], |r| {
                json_col(r, 0)
            })
            .optional()
        })
    }

    /// Records a new job as queued; returns its id.
    pub fn create_job(&self, kind: JobKind, request: &Value) -> rusqlite::Result<i64> {
        let t = now();
        self.with(|c| {
            c.execute(
                "INSERT INTO jobs (kind, status, request, created, updated) VALUES (?1, 'queued', ?2, ?3, ?3)",
                params![kind.name(), request.to_string(), t],
            )?;
            Ok(c.last_insert_rowid())
        })
    }

    /// Marks job `id` running for `worker` (the server's own pool);
    /// returns the attempt's number.
    pub fn start_job(&self, id: i64, worker: &str) -> rusqlite::Result<i64> {
        self.with(|c| {
            c.query_row(
                "UPDATE jobs SET status = 'running', attempts = attempts + 1, worker = ?2,
                 updated = ?3 WHERE id = ?1 RETURNING attempts",
                params![id, worker, now()],
                |r| r.get(0),
            )
        })
    }

    /// Stores how attempt `attempt` of job `id` ended, with the policy a
    /// training job made, in one transaction; `false` when the attempt no
    /// longer holds the job.
    pub fn finish_job(
        &self,
        id: i64,
        attempt: i64,
        end: &JobEnd,
        policy: Option<&(NewPolicy, ResultOf)>,
    ) -> rusqlite::Result<bool> {
        self.with(|c| {
            let tx = c.unchecked_transaction()?;
            let t = now();
            // The fenced end first: an attempt that no longer holds the job
            // (or a job that has ended) stores nothing.
            let n = tx.execute(
                "UPDATE jobs SET status = ?3, result = COALESCE(?4, result),
                 error = COALESCE(?5, error), updated = ?6, lease_until = NULL
                 WHERE id = ?1 AND attempts = ?2 AND status IN ('queued', 'running')",
                params![
                    id,
                    attempt,
                    end.status.name(),
                    end.result.as_ref().map(Value::to_string),
                    end.error.as_ref().map(Value::to_string),
                    t
                ],
            )?;
            if n == 0 {
                return Ok(false);
            }
            if let Some((p, result_of)) = policy {
                tx.execute(
                    "INSERT INTO policies (job_id, shape, mask, trained_steps, builds, doc, created)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                    params![
                        id,
                        p.shape,
                        p.mask,
                        p.trained_steps as i64,
                        p.builds,
                        p.doc.to_string(),
                        t
                    ],
                )?;
                let result = result_of(tx.last_insert_rowid());
                tx.execute(
                    "UPDATE jobs SET result = ?2 WHERE id = ?1",
                    params![id, result.to_string()],
                )?;
            }
            tx.commit()?;
            Ok(true)
        })
    }

    fn job_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<JobDoc> {
        Ok(JobDoc {
            id: r.get(0)?,
            kind: {
                let text: String = r.get(1)?;
                JobKind::parse(&text)
                    .ok_or_else(|| damaged(r, 1, format!("unknown job kind {text:?}")))?
            },
            status: {
                let text: String = r.get(2)?;
                JobStatus::parse(&text)
                    .ok_or_else(|| damaged(r, 2, format!("unknown job status {text:?}")))?
            },
            result: json_opt(r, 3)?,
            error: json_opt(r, 4)?,
            created: r.get(5)?,
            updated: r.get(6)?,
            progress: None,
            attempts: r.get::<_, i64>(7)?.clamp(0, u32::MAX as i64) as u32,
            worker: r.get(8)?,
        })
    }

    /// One job.
    pub fn job(&self, id: i64) -> rusqlite::Result<Option<JobDoc>> {
        self.with(|c| {
            c.query_row(
                "SELECT id, kind, status, result, error, created, updated, attempts, worker FROM jobs WHERE id = ?1",
                [id],
                Sqlite::job_row,
            )
            .optional()
        })
    }

    /// Every job, newest first (without results).
    pub fn jobs(&self) -> rusqlite::Result<Vec<JobDoc>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT id, kind, status, NULL, error, created, updated, attempts, worker FROM jobs ORDER BY id DESC",
            )?;
            let rows = st.query_map([], Sqlite::job_row)?;
            Ok(readable("job", rows))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn timestamps_are_rfc3339() {
        let t = now();
        assert_eq!(t.len(), 24, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z'), "{t}");
        assert_eq!(&t[10..11], "T");
        assert_eq!(&t[19..20], ".", "milliseconds: {t}");
        // Text order is time order.
        assert!(now() >= t);
    }

    #[test]
    fn designs_plans_and_jobs_round_trip_and_survive_a_reopen() {
        let dir = std::env::temp_dir().join(format!("brickplan-db-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.sqlite3");
        let _ = std::fs::remove_file(&path);
        let db = Sqlite::open(&path).unwrap();
        let shape = ShapeDoc {
            name: "wall".into(),
            size: [2, 1, 1],
            voxels: vec![[0, 0, 0], [1, 0, 0]],
            paint: Vec::new(),
        };
        let d = db.create_design("wall", &shape, "").unwrap().unwrap();
        assert_eq!(d.shape.as_ref(), Some(&shape));
        let id = d.id;
        assert!(db
            .update_design(id, None, None, Some("two layers"))
            .unwrap());
        db.create_plan(id, &json!({"steps": []})).unwrap();
        // The same shape again keeps the plan; another shape drops it.
        assert!(db.update_design(id, None, Some(&shape), None).unwrap());
        assert_eq!(db.plans(id).unwrap().len(), 1);
        // Painted, or renamed inside: the plans still build it.
        let painted = ShapeDoc {
            name: "painted wall".into(),
            paint: vec![brickplan_shared::format::doc::PaintDoc {
                colour: 4,
                voxels: vec![[1, 0, 0]],
            }],
            ..shape.clone()
        };
        assert!(db.update_design(id, None, Some(&painted), None).unwrap());
        assert_eq!(db.plans(id).unwrap().len(), 1);
        assert_eq!(db.design(id).unwrap().unwrap().shape, Some(painted));
        let taller = ShapeDoc {
            size: [2, 1, 2],
            ..shape.clone()
        };
        assert!(db.update_design(id, None, Some(&taller), None).unwrap());
        assert!(
            db.plans(id).unwrap().is_empty(),
            "the old plan no longer builds it"
        );
        assert!(db.update_design(id, None, Some(&shape), None).unwrap());
        db.create_plan(id, &json!({"steps": []})).unwrap();
        assert!(!db.update_design(9999, Some("x"), None, None).unwrap());
        let job = db.create_job(JobKind::Plan, &json!({})).unwrap();
        assert_eq!(db.start_job(job, "here").unwrap(), 1);
        drop(db);
        let db = Sqlite::open(&path).unwrap();
        assert_eq!(db.mark_interrupted().unwrap(), 1);
        assert_eq!(db.job(job).unwrap().unwrap().status, JobStatus::Interrupted);
        assert_eq!(db.design(id).unwrap().unwrap().notes, "two layers");
        assert_eq!(db.plans(id).unwrap().len(), 1);
        assert!(db.delete_design(id).unwrap());
        assert!(
            db.plans(id).unwrap().is_empty(),
            "plans go with their design"
        );
        assert!(!db.delete_design(id).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_job_ends_once_fenced_by_its_attempt_with_its_policy_or_not_at_all() {
        let (dir, _, db) = fresh("fence");
        let job = db.create_job(JobKind::Train, &json!({})).unwrap();
        let first = db.start_job(job, "a").unwrap();
        let second = db.start_job(job, "b").unwrap();
        assert_eq!((first, second), (1, 2));
        let end = JobEnd {
            status: JobStatus::Done,
            result: None,
            error: None,
        };
        let policy = (
            NewPolicy {
                shape: "s".into(),
                mask: "full".into(),
                trained_steps: 10,
                builds: true,
                doc: json!({"weights": []}),
            },
            Box::new(|id| json!({ "policy_id": id })) as ResultOf,
        );
        // The first attempt lost the job to the second: nothing is stored.
        assert!(!db.finish_job(job, first, &end, Some(&policy)).unwrap());
        assert!(
            db.policies().unwrap().is_empty(),
            "no policy without its job's end"
        );
        assert_eq!(db.job(job).unwrap().unwrap().status, JobStatus::Running);
        assert!(db.finish_job(job, second, &end, Some(&policy)).unwrap());
        let stored = db.job(job).unwrap().unwrap();
        let policies = db.policies().unwrap();
        assert_eq!(policies.len(), 1);
        assert_eq!(stored.result, Some(json!({ "policy_id": policies[0].id })));
        assert_eq!((stored.attempts, stored.worker.as_deref()), (2, Some("b")));
        // An ended job does not end again.
        assert!(!db.finish_job(job, second, &end, Some(&policy)).unwrap());
        assert_eq!(db.policies().unwrap().len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A new database in a fresh folder: the folder, the file, the database.
    fn fresh(name: &str) -> (std::path::PathBuf, std::path::PathBuf, Sqlite) {
        let dir = std::env::temp_dir().join(format!("brickplan-db-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.sqlite3");
        let _ = std::fs::remove_file(&path);
        let db = Sqlite::open(&path).unwrap();
        (dir, path, db)
    }

    fn one_voxel() -> ShapeDoc {
        ShapeDoc {
            name: "one".into(),
            size: [1, 1, 1],
            voxels: vec![[0, 0, 0]],
            paint: Vec::new(),
        }
    }

    #[test]
    fn a_damaged_file_is_refused_at_open() {
        let (dir, path, db) = fresh("file");
        let shape = one_voxel();
        for i in 0..200 {
            db.create_design(&format!("d{i}"), &shape, &"n".repeat(200))
                .unwrap();
        }
        drop(db);
        let mut bytes = std::fs::read(&path).unwrap();
        assert!(bytes.len() > 3 * 4096, "{} bytes", bytes.len());
        // Scribble over the second page (a b-tree page of the tables).
        for b in &mut bytes[4096..4096 + 512] {
            *b = 0xA5;
        }
        std::fs::write(&path, &bytes).unwrap();
        let e = Sqlite::open(&path)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("the database is damaged"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_damaged_row_is_an_error_naming_its_column_not_a_null() {
        let (dir, _, db) = fresh("damage");
        let shape = one_voxel();
        let id = db.create_design("one", &shape, "").unwrap().unwrap().id;
        let job = db.create_job(JobKind::Plan, &json!({})).unwrap();
        db.with(|c| {
            c.execute(
                "UPDATE designs SET shape = '{\"name\": 3' WHERE id = ?1",
                [id],
            )?;
            c.execute("UPDATE jobs SET status = 'paused' WHERE id = ?1", [job])
        })
        .unwrap();
        let e = db.design(id).unwrap_err().to_string();
        assert!(e.contains("damaged column shape: invalid type"), "{e}");
        let e = db.job(job).unwrap_err().to_string();
        assert!(
            e.contains("damaged column status: unknown job status \"paused\""),
            "{e}"
        );
        assert_eq!(db.designs().unwrap().len(), 1, "the list reads no shapes");
        // One unreadable row leaves the list, the others stay.
        let other = db.create_job(JobKind::Plan, &json!({})).unwrap();
        let listed: Vec<i64> = db.jobs().unwrap().iter().map(|j| j.id).collect();
        assert_eq!(listed, vec![other]);
        db.create_plan(id, &json!({"steps": []})).unwrap();
        db.create_plan(id, &json!({"steps": []})).unwrap();
        db.with(|c| {
            c.execute(
                "UPDATE plans SET plan = 'not json' WHERE id = (SELECT MIN(id) FROM plans)",
                [],
            )
        })
        .unwrap();
        assert_eq!(db.plans(id).unwrap().len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
