//! One writer per world in the browser. Tabs (and `storage="browser"` embeds) share one
//! IndexedDB, and two that wrote one world would each overwrite the other's chunks. So the
//! Web Locks API names the writer: the instance that holds the lock `strata.world.ID` writes
//! world ID; another that opens it only shows it, and waits in line for the lock — granted when
//! the writer closes, or hands the world over once it has saved (see `browser.rs`).
//!
//! The lock manager is reached through `Reflect`: web-sys puts it behind its unstable APIs.

use js_sys::{Function, Object, Promise, Reflect};
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::closure::Closure;
use wasm_bindgen::{JsCast, JsValue};

/// Where a world's lock is, for this instance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Holding {
    /// Asked for, not answered yet.
    Asking,
    /// This instance writes the world.
    Held,
    /// Another instance writes it; this one waits in line.
    Elsewhere,
}

struct State {
    holding: Holding,
    /// Resolving it lets the lock go.
    release: Option<Function>,
    /// Cancels a request still in line.
    abort: Option<web_sys::AbortController>,
    /// The lock was granted since the storage last looked: the world may have changed since
    /// this instance read it.
    granted: bool,
    /// Settled once the first answer is in.
    answered: Vec<Function>,
    dropped: bool,
    /// Asks the app for a frame when an answer lands between frames.
    waker: Waker,
}

/// Wakes the app for a frame when something lands between frames (a read, a lock, a message
/// from another tab): an idle app draws none until then. It has the app's egui context once
/// the app has started.
#[derive(Clone, Default)]
pub struct Waker(Rc<RefCell<Option<eframe::egui::Context>>>);

impl Waker {
    pub fn set(&self, ctx: eframe::egui::Context) {
        *self.0.borrow_mut() = Some(ctx);
    }

    pub fn wake(&self) {
        if let Some(ctx) = &*self.0.borrow() {
            ctx.request_repaint();
        }
    }
}

/// This instance's place with one world's lock. Dropped, it lets the lock go (or leaves the line).
pub struct WorldLock(Lock);

/// The lock, as the callbacks that hand it over outside a frame hold it (see [`WorldLock::lock`]).
#[derive(Clone)]
pub struct Lock {
    name: Rc<str>,
    state: Rc<RefCell<State>>,
}

fn lock_manager() -> Option<JsValue> {
    let navigator = web_sys::window()?.navigator();
    Reflect::get(&navigator, &"locks".into()).ok().filter(|l| !l.is_undefined() && !l.is_null())
}

impl WorldLock {
    /// Asks for world `id`'s lock now; when another instance holds it, waits in line for it
    /// if `queue`, else gives up.
    pub fn ask(id: &str, queue: bool, waker: Waker) -> Self {
        let state =
            State { holding: Holding::Asking, release: None, abort: None, granted: false, answered: Vec::new(), dropped: false, waker };
        let lock = Lock { name: format!("strata.world.{id}").into(), state: Rc::new(RefCell::new(state)) };
        if lock_manager().is_none() {
            // No lock manager (an old browser, or a page that is not a secure context): there is
            // no way to agree on a writer, so each instance writes, as before locks existed.
            log::warn!("this browser has no Web Locks: two tabs on one world would overwrite each other's edits");
            answer(&lock.state, Holding::Held);
        } else {
            request(&lock.name, &lock.state, if queue { Ask::NowThenQueue } else { Ask::Now });
        }
        Self(lock)
    }

    /// The lock itself, for a callback that may hand it over.
    pub fn lock(&self) -> Lock {
        self.0.clone()
    }

    pub fn holding(&self) -> Holding {
        self.0.holding()
    }

    /// Whether the lock was granted since the last call (without a lock manager: never).
    pub fn take_granted(&self) -> bool {
        std::mem::take(&mut self.0.state.borrow_mut().granted)
    }

    /// Whether the lock was granted and [`WorldLock::take_granted`] has not yet been asked.
    pub fn is_granted_unseen(&self) -> bool {
        self.0.state.borrow().granted
    }

    /// Whether the browser can name one writer at all (it has the Web Locks API).
    pub fn is_supported() -> bool {
        lock_manager().is_some()
    }

    /// Settles once the first answer (held, or held elsewhere) is in.
    pub async fn answered(&self) {
        if self.holding() != Holding::Asking {
            return;
        }
        let promise = Promise::new(&mut |resolve, _| self.0.state.borrow_mut().answered.push(resolve));
        let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
    }

    /// Lets the lock go to the next in line, and waits in line again behind it.
    pub fn hand_over(&self) {
        self.0.hand_over();
    }
}

impl Lock {
    pub fn holding(&self) -> Holding {
        self.state.borrow().holding
    }

    /// See [`WorldLock::hand_over`].
    pub fn hand_over(&self) {
        let release = {
            let mut s = self.state.borrow_mut();
            s.holding = Holding::Elsewhere;
            s.release.take()
        };
        if let Some(release) = release {
            let _ = release.call0(&JsValue::UNDEFINED);
            request(&self.name, &self.state, Ask::Queue);
        }
    }
}

fn answer(state: &RefCell<State>, holding: Holding) {
    let (answered, waker) = {
        let mut s = state.borrow_mut();
        s.holding = holding;
        (std::mem::take(&mut s.answered), s.waker.clone())
    };
    for resolve in answered {
        let _ = resolve.call0(&JsValue::UNDEFINED);
    }
    waker.wake();
}

impl Drop for WorldLock {
    fn drop(&mut self) {
        let mut s = self.0.state.borrow_mut();
        s.dropped = true;
        if let Some(release) = s.release.take() {
            let _ = release.call0(&JsValue::UNDEFINED);
        }
        if let Some(abort) = s.abort.take() {
            abort.abort();
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Ask {
    /// Only if no one holds it.
    Now,
    /// Now, or else in line.
    NowThenQueue,
    /// In line.
    Queue,
}

/// Asks the lock manager for `name`; the answer lands in `state`.
fn request(name: &str, state: &Rc<RefCell<State>>, ask: Ask) {
    let Some(locks) = lock_manager() else { return };
    let options = Object::new();
    let _ = Reflect::set(&options, &"ifAvailable".into(), &JsValue::from(ask != Ask::Queue));
    if ask == Ask::Queue
        && let Ok(abort) = web_sys::AbortController::new()
    {
        let _ = Reflect::set(&options, &"signal".into(), &abort.signal());
        state.borrow_mut().abort = Some(abort);
    }
    let (name_again, granted_state) = (name.to_string(), state.clone());
    let granted = Closure::once_into_js(move |lock: JsValue| -> JsValue {
        if granted_state.borrow().dropped {
            // Gone meanwhile: returning lets the lock go at once.
            return JsValue::UNDEFINED;
        }
        if lock.is_null() {
            answer(&granted_state, Holding::Elsewhere);
            if ask == Ask::NowThenQueue {
                request(&name_again, &granted_state, Ask::Queue);
            }
            return JsValue::UNDEFINED;
        }
        // Held until this promise settles (see `hand_over` and `drop`).
        let held = Promise::new(&mut |resolve, _| {
            let mut s = granted_state.borrow_mut();
            s.release = Some(resolve);
            s.abort = None;
            s.granted = true;
        });
        answer(&granted_state, Holding::Held);
        held.into()
    });
    let asked = Reflect::get(&locks, &"request".into())
        .ok()
        .and_then(|f| f.dyn_into::<Function>().ok())
        .and_then(|f| f.call3(&locks, &name.into(), &options, &granted).ok())
        .and_then(|p| p.dyn_into::<Promise>().ok());
    match asked {
        // A request that leaves the line (the instance went, or the page) rejects: not an
        // error anyone should see.
        Some(p) => {
            let ignore = Closure::once_into_js(|_: JsValue| {});
            let _ = Reflect::get(&p, &"catch".into()).ok().and_then(|c| c.dyn_into::<Function>().ok()).map(|c| c.call1(&p, &ignore));
        }
        // Refused: this tab cannot know whether another one writes the world, so it does not.
        None => {
            log::warn!("the browser refused to name this world's writer; this tab only shows it");
            answer(state, Holding::Elsewhere);
        }
    }
}
