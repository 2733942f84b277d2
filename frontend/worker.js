// The planner's web worker: the same wasm module as the page, used only for
// `plan_in_worker`, so that a long search never freezes the UI.
import init, { plan_in_worker } from "./brickplan_frontend.js";

const ready = init();
self.onmessage = async (event) => {
  await ready;
  plan_in_worker(event.data);
};
