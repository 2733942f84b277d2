//! The browser side of the app (wasm32 only): the planner's web worker, the
//! server's REST API through `fetch`, file picking and downloads, local
//! storage, the page's clock, and the status element the browser test reads.
//!
//! Everything asynchronous reports into an [`Inbox`] that the app drains once
//! per frame; nothing here touches the app's state directly.

use std::cell::RefCell;
use std::rc::Rc;

use brickplan_shared::format::doc::{
    Design, DesignRequest, ErrorBody, JobDoc, JobEvent, JobStatus,
};
use eframe::egui;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

/// Something that happened outside the frame loop.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The planner's best partial build covers `covered` of `target` voxels.
    Progress {
        /// Covered voxels.
        covered: usize,
        /// Target voxels.
        target: usize,
    },
    /// The planner's answer (a plan document or `{"error", "detail"}`).
    Answer(String),
    /// A file the user picked or dropped.
    File {
        /// Its name.
        name: String,
        /// Its content.
        bytes: Vec<u8>,
    },
    /// The server's designs.
    Designs {
        /// `(id, name)` of each.
        list: Vec<(i64, String)>,
        /// Whether the count becomes the notice: a list the user asked for
        /// says how many there are; the refresh after a rename or delete
        /// leaves that outcome's notice in place.
        announce: bool,
    },
    /// A design's shape from the server (JSON text).
    Design(String),
    /// A message for the user.
    Notice(String),
    /// A running training job's latest reward-curve point.
    Curve(brickplan_shared::format::doc::CurvePointDoc),
    /// A training job's end: its result or an error body (JSON text).
    Trained(String),
}

/// Events waiting for the next frame.
#[derive(Clone, Default)]
pub struct Inbox {
    queue: Rc<RefCell<Vec<Event>>>,
    ctx: Rc<RefCell<Option<egui::Context>>>,
}

impl Inbox {
    /// Lets pushes wake the frame loop.
    pub fn attach(&self, ctx: &egui::Context) {
        *self.ctx.borrow_mut() = Some(ctx.clone());
    }

    /// Queues `e` and asks for a frame.
    pub fn push(&self, e: Event) {
        self.queue.borrow_mut().push(e);
        if let Some(ctx) = self.ctx.borrow().as_ref() {
            ctx.request_repaint();
        }
    }

    /// Takes every queued event.
    pub fn drain(&self) -> Vec<Event> {
        std::mem::take(&mut *self.queue.borrow_mut())
    }
}

fn window() -> Option<web_sys::Window> {
    web_sys::window()
}

/// Milliseconds since the page loaded.
pub fn now_ms() -> f64 {
    window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// A query parameter of the page's URL.
pub fn query(name: &str) -> Option<String> {
    let search = window()?.location().search().ok()?;
    web_sys::UrlSearchParams::new_with_str(&search)
        .ok()?
        .get(name)
}

/// Writes `text` into the page's `#status` element and, with `title`, the
/// document title (what the browser test reads).
pub fn report(text: &str, title: Option<&str>) {
    let Some(doc) = window().and_then(|w| w.document()) else {
        return;
    };
    if let Some(el) = doc.get_element_by_id("status") {
        el.set_text_content(Some(text));
    }
    if let Some(t) = title {
        doc.set_title(t);
    }
}

/// Offers `text` as a download named `name`.
pub fn download(name: &str, text: &str, mime: &str) -> Result<(), String> {
    download_bytes(name, text.as_bytes(), mime)
}

/// Offers `bytes` for download as the file `name`.
pub fn download_bytes(name: &str, bytes: &[u8], mime: &str) -> Result<(), String> {
    let err = |e: JsValue| format!("download failed: {e:?}");
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let opts = web_sys::BlobPropertyBag::new();
    opts.set_type(mime);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &opts).map_err(err)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(err)?;
    let doc = window().and_then(|w| w.document()).ok_or("no document")?;
    let a: web_sys::HtmlAnchorElement = doc
        .create_element("a")
        .map_err(err)?
        .dyn_into()
        .map_err(|_| "no anchor element".to_string())?;
    a.set_href(&url);
    a.set_download(name);
    a.click();
    let _ = web_sys::Url::revoke_object_url(&url);
    Ok(())
}

/// Opens the browser's file picker; the chosen file arrives as [`Event::File`].
pub fn pick_file(inbox: &Inbox) {
    let Some(doc) = window().and_then(|w| w.document()) else {
        return;
    };
    let Ok(input) = doc
        .create_element("input")
        .map(|e| e.unchecked_into::<web_sys::HtmlInputElement>())
    else {
        return;
    };
    input.set_type("file");
    input.set_accept(".json,.vox,.ldr,.mpd");
    let inbox = inbox.clone();
    let target = input.clone();
    let on_change = Closure::<dyn FnMut()>::new(move || {
        let Some(file) = target.files().and_then(|f| f.get(0)) else {
            return;
        };
        let inbox = inbox.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.name();
            match JsFuture::from(file.array_buffer()).await {
                Ok(buf) => inbox.push(Event::File {
                    name,
                    bytes: js_sys::Uint8Array::new(&buf).to_vec(),
                }),
                Err(e) => inbox.push(Event::Notice(format!("could not read {name}: {e:?}"))),
            }
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget();
    input.click();
}

const STORE_KEY: &str = "brickplan.designs";

fn storage() -> Option<web_sys::Storage> {
    window()?.local_storage().ok()?
}

/// Designs kept in the browser: name → shape JSON.
pub fn local_designs() -> serde_json::Map<String, serde_json::Value> {
    storage()
        .and_then(|s| s.get_item(STORE_KEY).ok().flatten())
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.as_object().cloned())
        .unwrap_or_default()
}

/// Keeps `shape_json` in the browser under `name`.
pub fn save_local(name: &str, shape_json: &str) -> Result<(), String> {
    let mut all = local_designs();
    let v: serde_json::Value = serde_json::from_str(shape_json).map_err(|e| e.to_string())?;
    all.insert(name.to_string(), v);
    keep_local(all)
}

/// Renames a design kept in the browser.
pub fn rename_local(old: &str, new: &str) -> Result<(), String> {
    let mut all = local_designs();
    crate::session::rename_kept(&mut all, old, new)?;
    keep_local(all)
}

/// Forgets a design kept in the browser.
pub fn delete_local(name: &str) -> Result<(), String> {
    let mut all = local_designs();
    all.remove(name);
    keep_local(all)
}

fn keep_local(all: serde_json::Map<String, serde_json::Value>) -> Result<(), String> {
    let s = storage().ok_or("this browser keeps no local storage")?;
    s.set_item(STORE_KEY, &serde_json::Value::Object(all).to_string())
        .map_err(|_| "local storage is full or disabled".to_string())
}

/// The planner running in a web worker (the UI keeps drawing meanwhile).
pub struct WorkerPlan {
    worker: web_sys::Worker,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::Event)>,
}

impl WorkerPlan {
    /// Starts `worker.js` on `request`; progress and the answer arrive in `inbox`.
    pub fn start(request: &str, inbox: &Inbox) -> Result<Self, String> {
        let opts = web_sys::WorkerOptions::new();
        opts.set_type(web_sys::WorkerType::Module);
        let worker = web_sys::Worker::new_with_options("./worker.js", &opts)
            .map_err(|e| format!("could not start the planner's worker: {e:?}"))?;
        let errors = inbox.clone();
        let inbox = inbox.clone();
        let on_message =
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |m: web_sys::MessageEvent| {
                let data = m.data();
                let field = |k: &str| js_sys::Reflect::get(&data, &JsValue::from_str(k)).ok();
                if let Some(a) = field("answer").and_then(|v| v.as_string()) {
                    inbox.push(Event::Answer(a));
                } else if let (Some(c), Some(t)) = (
                    field("covered").and_then(|v| v.as_f64()),
                    field("target").and_then(|v| v.as_f64()),
                ) {
                    inbox.push(Event::Progress {
                        covered: c as usize,
                        target: t as usize,
                    });
                }
            });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        // A worker that cannot load (or panics) answers with an error, so the
        // page never waits for it forever.
        let on_error = Closure::<dyn FnMut(web_sys::Event)>::new(move |_e: web_sys::Event| {
            errors.push(Event::Answer(fail_body(
                "no plan",
                "the planner's worker failed (see the browser console)".into(),
            )));
        });
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        worker
            .post_message(&JsValue::from_str(request))
            .map_err(|e| format!("could not reach the planner's worker: {e:?}"))?;
        Ok(WorkerPlan {
            worker,
            _on_message: on_message,
            _on_error: on_error,
        })
    }
}

impl Drop for WorkerPlan {
    fn drop(&mut self) {
        self.worker.terminate();
    }
}

/// Seconds since the worker started, by its own clock (a plain function: the
/// planner's stability analysis asks it inside its simplex).
fn worker_now_s() -> f64 {
    let scope: web_sys::DedicatedWorkerGlobalScope = js_sys::global().unchecked_into();
    scope.performance().map_or(0.0, |p| p.now()) / 1e3
}

/// The worker's entry: plans `request` and posts progress and the answer
/// back to the page (`worker.js` calls it).
#[wasm_bindgen]
pub fn plan_in_worker(request: String) {
    let scope: web_sys::DedicatedWorkerGlobalScope = js_sys::global().unchecked_into();
    let post = |v: &JsValue| {
        let _ = scope.post_message(v);
    };
    let mut last = 0usize;
    let mut progress = |covered: usize, target: usize| {
        if covered > last {
            last = covered;
            let o = js_sys::Object::new();
            let _ = js_sys::Reflect::set(&o, &"covered".into(), &(covered as f64).into());
            let _ = js_sys::Reflect::set(&o, &"target".into(), &(target as f64).into());
            post(&o);
        }
    };
    let answer = crate::request::plan(&request, worker_now_s, &mut progress);
    let o = js_sys::Object::new();
    let _ = js_sys::Reflect::set(&o, &"answer".into(), &answer.into());
    post(&o);
}

async fn fetch(method: &str, url: &str, body: Option<&str>) -> Result<(u16, String), String> {
    let err = |e: JsValue| format!("{method} {url}: {e:?}");
    let init = web_sys::RequestInit::new();
    init.set_method(method);
    if let Some(b) = body {
        init.set_body(&JsValue::from_str(b));
        let h = web_sys::Headers::new().map_err(err)?;
        h.set("content-type", "application/json").map_err(err)?;
        init.set_headers(&h);
    }
    let req = web_sys::Request::new_with_str_and_init(url, &init).map_err(err)?;
    let w = window().ok_or("no window")?;
    let resp: web_sys::Response = JsFuture::from(w.fetch_with_request(&req))
        .await
        .map_err(|_| format!("the server at {url} cannot be reached"))?
        .dyn_into()
        .map_err(err)?;
    let text = JsFuture::from(resp.text().map_err(err)?)
        .await
        .map_err(err)?
        .as_string()
        .unwrap_or_default();
    Ok((resp.status(), text))
}

fn error_text(status: u16, body: &str) -> String {
    match serde_json::from_str::<ErrorBody>(body) {
        Ok(e) => e.line(),
        Err(_) => format!("the server answered {status}"),
    }
}

/// A job on the server (a plan or a training), followed through its
/// Server-Sent Events (`GET /api/v1/jobs/{id}/events`) until it ends.
pub struct ServerJob {
    cancelled: Rc<RefCell<bool>>,
    job: Rc<RefCell<Option<i64>>>,
    stream: Rc<RefCell<Option<JobStream>>>,
}

/// A plan being made on the server.
pub type ServerPlan = ServerJob;

/// What a job's events tell the page.
#[derive(Clone, Copy)]
enum Follow {
    /// A plan: the best partial build.
    Plan,
    /// A training: the reward curve so far.
    Training,
}

impl Follow {
    /// The error a failed start answers with.
    fn what(self) -> &'static str {
        match self {
            Follow::Plan => "no plan",
            Follow::Training => "not trained",
        }
    }

    /// The job's end as the app's event.
    fn end(self, answer: String) -> Event {
        match self {
            Follow::Plan => Event::Answer(answer),
            Follow::Training => Event::Trained(answer),
        }
    }
}

/// An open event stream and the listeners that live as long as it does.
struct JobStream {
    source: web_sys::EventSource,
    _listeners: Vec<Closure<dyn FnMut(web_sys::MessageEvent)>>,
    _on_error: Closure<dyn FnMut(web_sys::Event)>,
}

impl Drop for JobStream {
    fn drop(&mut self) {
        self.source.close();
    }
}

/// An error body `{"error": what, "detail": detail}` as text.
pub fn fail_body(what: &str, detail: String) -> String {
    serde_json::to_string(&ErrorBody::new(what, detail)).unwrap_or_default()
}

impl ServerJob {
    /// Posts `request` as a plan job and follows it; the answer comes as
    /// [`Event::Answer`].
    pub fn start(request: String, inbox: &Inbox) -> Self {
        ServerJob::follow(request, "/api/v1/plan?async=true", Follow::Plan, inbox)
    }

    /// Posts `request` as a training job and follows it: [`Event::Curve`]
    /// at each update, [`Event::Trained`] at the end.
    pub fn train(request: String, inbox: &Inbox) -> Self {
        ServerJob::follow(request, "/api/v1/jobs", Follow::Training, inbox)
    }

    fn follow(request: String, path: &'static str, kind: Follow, inbox: &Inbox) -> Self {
        let job = ServerJob {
            cancelled: Rc::new(RefCell::new(false)),
            job: Rc::new(RefCell::new(None)),
            stream: Rc::new(RefCell::new(None)),
        };
        let (c, j, stream, inbox) = (
            job.cancelled.clone(),
            job.job.clone(),
            job.stream.clone(),
            inbox.clone(),
        );
        wasm_bindgen_futures::spawn_local(async move {
            let started = match fetch("POST", path, Some(&request)).await {
                Ok((202, body)) => serde_json::from_str::<JobDoc>(&body)
                    .map_err(|e| format!("the server started no job ({e})")),
                Ok((status, body)) => Err(error_text(status, &body)),
                Err(e) => Err(e),
            };
            if *c.borrow() {
                return;
            }
            match started.and_then(|doc| {
                *j.borrow_mut() = Some(doc.id);
                JobStream::open(doc.id, kind, &inbox)
            }) {
                Ok(s) => *stream.borrow_mut() = Some(s),
                Err(e) => inbox.push(kind.end(fail_body(kind.what(), e))),
            }
        });
        job
    }

    /// Asks the server to stop the job, and stops following it.
    pub fn cancel(&self) {
        *self.cancelled.borrow_mut() = true;
        if let Some(s) = self.stream.borrow().as_ref() {
            s.source.close();
        }
        if let Some(id) = *self.job.borrow() {
            wasm_bindgen_futures::spawn_local(async move {
                let _ = fetch("DELETE", &format!("/api/v1/jobs/{id}"), None).await;
            });
        }
    }
}

impl JobStream {
    /// Follows job `id`'s events: progress into `inbox` as it runs, then its
    /// end (the result, or the error body the synchronous call would answer).
    fn open(id: i64, kind: Follow, inbox: &Inbox) -> Result<JobStream, String> {
        let url = format!("/api/v1/jobs/{id}/events");
        let source = web_sys::EventSource::new(&url)
            .map_err(|e| format!("cannot follow the job at {url}: {e:?}"))?;
        let data = |m: &web_sys::MessageEvent| -> Option<JobEvent> {
            serde_json::from_str(&m.data().as_string()?).ok()
        };
        let mut listeners = Vec::new();
        let on_progress = {
            let inbox = inbox.clone();
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |m: web_sys::MessageEvent| {
                let Some(e) = data(&m) else { return };
                match kind {
                    Follow::Plan => inbox.push(Event::Progress {
                        covered: e.best_covered,
                        target: e.target,
                    }),
                    Follow::Training => {
                        if let Some(p) = e.point {
                            inbox.push(Event::Curve(p));
                        }
                    }
                }
            })
        };
        source
            .add_event_listener_with_callback("progress", on_progress.as_ref().unchecked_ref())
            .map_err(|e| format!("{e:?}"))?;
        listeners.push(on_progress);
        for name in ["done", "failed", "cancelled"] {
            let (inbox, src) = (inbox.clone(), source.clone());
            let on_end = Closure::<dyn FnMut(web_sys::MessageEvent)>::new(
                move |m: web_sys::MessageEvent| {
                    // The stream ends here; no reconnection.
                    src.close();
                    let answer = match data(&m) {
                        Some(JobEvent {
                            status: JobStatus::Done,
                            result: Some(r),
                            ..
                        }) => r.to_string(),
                        Some(JobEvent { error: Some(e), .. }) if e.is_object() => e.to_string(),
                        Some(e) => fail_body(
                            kind.what(),
                            format!("the job ended {} without a result", e.status.name()),
                        ),
                        None => fail_body(kind.what(), "an unreadable job event".into()),
                    };
                    inbox.push(kind.end(answer));
                },
            );
            source
                .add_event_listener_with_callback(name, on_end.as_ref().unchecked_ref())
                .map_err(|e| format!("{e:?}"))?;
            listeners.push(on_end);
        }
        // The browser reconnects a dropped stream by itself (the server then
        // sends the job's current state); a stream it gives up on (the server
        // gone, or the job unknown) ends the job for the page.
        let (inbox, src) = (inbox.clone(), source.clone());
        let on_error = Closure::<dyn FnMut(web_sys::Event)>::new(move |_e: web_sys::Event| {
            if src.ready_state() == web_sys::EventSource::CLOSED {
                inbox.push(kind.end(fail_body(
                    kind.what(),
                    "the server stopped sending the job's events".into(),
                )));
            }
        });
        source.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        Ok(JobStream {
            source,
            _listeners: listeners,
            _on_error: on_error,
        })
    }
}

/// Saves a design on the server.
pub fn save_on_server(name: String, shape_json: String, inbox: &Inbox) {
    let inbox = inbox.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let request = DesignRequest {
            name: name.clone(),
            shape: serde_json::from_str(&shape_json).unwrap_or_default(),
            notes: None,
        };
        let body = serde_json::to_string(&request).unwrap_or_default();
        let msg = match fetch("POST", "/api/v1/designs", Some(&body)).await {
            Ok((201, _)) | Ok((200, _)) => format!("saved {name} on the server"),
            Ok((s, b)) => format!("not saved: {}", error_text(s, &b)),
            Err(e) => format!("not saved ({e}); keep it in the browser instead"),
        };
        inbox.push(Event::Notice(msg));
    });
}

/// Renames design `id` on the server (`PUT /api/v1/designs/{id}`), then
/// lists the designs again.
pub fn rename_server_design(id: i64, name: String, inbox: &Inbox) {
    let inbox = inbox.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let body = serde_json::json!({ "name": name }).to_string();
        let msg = match fetch("PUT", &format!("/api/v1/designs/{id}"), Some(&body)).await {
            Ok((200, _)) => format!("design #{id} is now {name}"),
            Ok((s, b)) => format!("not renamed: {}", error_text(s, &b)),
            Err(e) => format!("not renamed: {e}"),
        };
        inbox.push(Event::Notice(msg));
        list_designs(&inbox, false);
    });
}

/// Deletes design `id` on the server, then lists the designs again.
pub fn delete_server_design(id: i64, inbox: &Inbox) {
    let inbox = inbox.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let msg = match fetch("DELETE", &format!("/api/v1/designs/{id}"), None).await {
            Ok((200, _)) | Ok((204, _)) => format!("design #{id} deleted"),
            Ok((s, b)) => format!("not deleted: {}", error_text(s, &b)),
            Err(e) => format!("not deleted: {e}"),
        };
        inbox.push(Event::Notice(msg));
        list_designs(&inbox, false);
    });
}

/// Lists the server's designs (the user asked: the count is the notice).
pub fn list_server_designs(inbox: &Inbox) {
    list_designs(inbox, true);
}

/// Fetches the list of designs; `announce` as in [`Event::Designs`].
fn list_designs(inbox: &Inbox, announce: bool) {
    let inbox = inbox.clone();
    wasm_bindgen_futures::spawn_local(async move {
        match fetch("GET", "/api/v1/designs", None).await {
            Ok((200, body)) => match serde_json::from_str::<Vec<Design>>(&body) {
                Ok(list) => {
                    inbox.push(Event::Designs {
                        list: list.into_iter().map(|d| (d.id, d.name)).collect(),
                        announce,
                    });
                }
                Err(e) => inbox.push(Event::Notice(format!("unreadable list of designs: {e}"))),
            },
            Ok((s, b)) => inbox.push(Event::Notice(error_text(s, &b))),
            Err(e) => inbox.push(Event::Notice(format!("{e}: working offline"))),
        }
    });
}

/// Opens a design from the server.
pub fn open_server_design(id: i64, inbox: &Inbox) {
    let inbox = inbox.clone();
    wasm_bindgen_futures::spawn_local(async move {
        match fetch("GET", &format!("/api/v1/designs/{id}"), None).await {
            Ok((200, body)) => match serde_json::from_str::<Design>(&body) {
                Ok(Design {
                    shape: Some(shape), ..
                }) => inbox.push(Event::Design(
                    serde_json::to_string(&shape).unwrap_or_default(),
                )),
                Ok(_) => inbox.push(Event::Notice("the design came without its shape".into())),
                Err(e) => inbox.push(Event::Notice(format!("unreadable design: {e}"))),
            },
            Ok((s, b)) => inbox.push(Event::Notice(error_text(s, &b))),
            Err(e) => inbox.push(Event::Notice(e)),
        }
    });
}
