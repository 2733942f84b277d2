//! # brickplan-frontend
//!
//! The web app: an egui/eframe UI compiled to `wasm32-unknown-unknown` and
//! rendered with wgpu (WebGPU where the browser has it, WebGL2 elsewhere).
//!
//! Data in: the example shapes compiled in ([`session::EXAMPLES`]), files the
//! user picks or drops (shape JSON, StableLego task graphs, `.vox`), designs
//! from the browser's local storage or the server. The user sculpts them
//! ([`sculpt`]), plans them in a web worker running the shared crate's
//! planner with the whole mask, or on the server's REST API for large shapes
//! ([`request`]), and steps through the build ([`stepper`]) in a 3D view
//! ([`camera`], [`scene`]). A policy can be trained on the server, its
//! reward curve plotted as the job runs ([`training`]). Data out: downloads of the shape, LDraw with
//! steps, and bills of materials; designs saved locally or on the server.
//!
//! The toolkit-free modules build natively and carry the tests; the GUI
//! (`app`), the GPU renderer (`render`) and the browser glue (`web`) exist
//! only on wasm32.

pub mod camera;
pub mod request;
pub mod scene;
pub mod sculpt;
pub mod session;
pub mod stepper;
pub mod training;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;

#[cfg(target_arch = "wasm32")]
mod entry {
    use wasm_bindgen::prelude::*;
    use wasm_bindgen::JsCast;

    /// Starts the app on the canvas with id `canvas_id`.
    #[wasm_bindgen]
    pub async fn start(canvas_id: String) -> Result<(), JsValue> {
        let document = web_sys::window()
            .and_then(|w| w.document())
            .ok_or_else(|| JsValue::from_str("no document"))?;
        let canvas = document
            .get_element_by_id(&canvas_id)
            .ok_or_else(|| JsValue::from_str("no canvas with that id"))?
            .dyn_into::<web_sys::HtmlCanvasElement>()?;
        let options = eframe::WebOptions {
            depth_buffer: 24,
            ..Default::default()
        };
        eframe::WebRunner::new()
            .start(
                canvas,
                options,
                Box::new(|cc| Ok(Box::new(crate::app::App::new(cc)))),
            )
            .await
    }
}
