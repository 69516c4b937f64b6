//! Promises that always settle. A request waits inside the instance (a command for its next
//! frame, a stroke for the server's acknowledgement); if the instance is destroyed first, what
//! held the request is dropped, and its promise rejects with one sentence instead of leaving the
//! caller's `await` waiting forever.

use js_sys::{Function, Promise};
use wasm_bindgen::JsValue;

/// Why a request's promise rejects when its instance went away before answering.
pub const DESTROYED: &str = "this Strata instance was destroyed before it answered";

/// The two ends of a promise: settled once, or rejected when dropped unsettled.
pub struct Settle {
    resolve: Function,
    reject: Function,
    settled: bool,
}

impl Settle {
    /// A new promise and its ends.
    pub fn new() -> (Promise, Option<Self>) {
        let mut ends = None;
        let promise = Promise::new(&mut |resolve, reject| ends = Some(Self { resolve, reject, settled: false }));
        (promise, ends)
    }

    pub fn resolve(mut self, value: &JsValue) {
        self.settled = true;
        let _ = self.resolve.call1(&JsValue::NULL, value);
    }

    pub fn reject(mut self, why: &str) {
        self.settled = true;
        let _ = self.reject.call1(&JsValue::NULL, &js_sys::Error::new(why));
    }
}

impl Drop for Settle {
    fn drop(&mut self) {
        if !self.settled {
            let _ = self.reject.call1(&JsValue::NULL, &js_sys::Error::new(DESTROYED));
        }
    }
}
