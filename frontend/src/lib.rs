//! # brickplan-frontend
//!
//! The web app: an egui/eframe UI compiled to `wasm32-unknown-unknown` and
//! rendered with wgpu. Shapes enter from the examples compiled in
//! ([`session::EXAMPLES`]); the plan is made in the page by the shared crate
//! (the whole mask runs in the browser); the user steps through it layer by
//! layer with colour-coded bricks. Nothing leaves the page yet (the REST client
//! comes with the server).
//!
//! [`session`] holds the toolkit-free state and builds natively too; the GUI
//! and the wasm entry point exist only on wasm32.

pub mod session;

#[cfg(target_arch = "wasm32")]
mod app;

#[cfg(target_arch = "wasm32")]
mod web {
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
        eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions::default(),
                Box::new(|_cc| Ok(Box::new(crate::app::App::default()))),
            )
            .await
    }
}
