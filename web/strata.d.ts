// Types for strata.js: `mount()`, its handle, the options, every event's `detail`, and the
// `<strata-terrain>` element (in `HTMLElementTagNameMap`, so `querySelector` knows it).
// web/tests/vite-app/usage.ts type-checks against this; keep both true to strata.js and
// the wasm (web/src: options in src/options.rs, events in report.rs and live.rs).

/** A list of numbers, or the same as text with commas (`[0, 60, 0]` or `"0,60,0"`). */
export type Numbers<N extends number[]> = N | string;

/** `mount`'s options and the element's attributes; each is checked, a mistake said in one sentence. */
export interface StrataOptions {
  /** The terrain's seed, 0 to 4294967295 (default 7). */
  seed?: number | string;
  /** The density preset and its parameters: `"terrain"` (default), `"sphere:radius=20"`, … */
  density?: string;
  /** How fine the view: `"auto"` (the default: `"fine"` on a hardware GPU, `"standard"` on a software one), `"standard"` (radius 4, 6 levels) or `"fine"` (radius 8, 5 levels: coarse cells half the size on screen, four times the triangles). */
  quality?: 'auto' | 'standard' | 'fine';
  /** Full-detail chunks around the camera, 0 to 16 (3 or more with levels), over the quality's. */
  radius?: number | string;
  /** Coarser levels of detail beyond them, each twice as coarse and as far, 0 to 12. */
  levels?: number | string;
  /** Where the camera starts, in voxels (within ±10⁷). */
  position?: Numbers<[x: number, y: number, z: number]>;
  /** The camera's yaw and pitch in degrees (yaw 0 looks along −Z). */
  look?: Numbers<[yaw: number, pitch: number]>;
  /** `"none"` (the default for embeds) or `"browser"`: keep the world in this browser's storage. */
  storage?: 'none' | 'browser';
  /**
   * The side panel: left out, it starts open where the view is 700 px wide or more and collapsed
   * behind a small button where it is not; `true` opens it, `false` hides it.
   */
  panel?: boolean | 'true' | 'false';
  /** `"auto"` (lowered while frames are slow) or a fixed 0.25 to 1. */
  'render-scale'?: 'auto' | number | string;
  /** `"auto"` (the default: `"normal"` where the GPU's limits fit it), `"normal"` (about 100 MiB of GPU memory) or `"small"` (about 38 MiB). */
  memory?: 'auto' | 'normal' | 'small';
  /** A world saved in this browser (its id), or a shared world's whole link. */
  world?: string;
  /** `"mesh"`: runs the meshing benchmark on this GPU instead of a world (a `bench` event). */
  bench?: 'mesh';
  /**
   * The folder (absolute, or relative to the page) that holds strata-web_bg.wasm when it is not
   * beside strata.js: a CDN, or where a bundler put it. The page's first instance loads it.
   */
  baseUrl?: string | URL;
}

export type BrushMode = 'raise' | 'dig' | 'smooth' | 'flatten' | 'paint';
export type BrushShape = 'sphere' | 'cube';
export type Material = 'auto' | 'grass' | 'rock' | 'dirt' | 'sand' | 'snow';

/** The brush the person sculpts with (left-out fields take the defaults). */
export interface Brush {
  mode?: BrushMode;
  shape?: BrushShape;
  /** Voxels, 1 to 32. */
  radius?: number;
  strength?: number;
  /** The outer share of the radius over which the brush fades, 0 to 1. */
  falloff?: number;
  /** What paint lays down (`auto` takes paint off); left out, it stays as it was. */
  material?: Material;
}

/** One scripted stroke, as `strata --edits` reads them. */
export interface Stroke {
  mode: BrushMode;
  centre: [x: number, y: number, z: number];
  radius: number;
  shape?: BrushShape;
  /** Density added per step (raise, dig), or the blend rate (smooth, flatten). */
  strength?: number;
  steps?: number;
  /** Flatten's plane normal (default straight up); the plane goes through the centre. */
  normal?: [x: number, y: number, z: number];
  material?: Material;
  falloff?: number;
}

/** The figures `stats` events carry and `handle.stats()` returns. */
export interface Stats {
  frames: number;
  ready: boolean;
  fps: number;
  frameMs: number;
  renderScale: number;
  chunks: number;
  queued: number;
  triangles: number;
  position: [x: number, y: number, z: number];
  /** Degrees. */
  yaw: number;
  pitch: number;
  edits: number;
  undoSteps: number;
  redoSteps: number;
  /** Whether every edit is saved (in the browser's storage, with `storage: "browser"`). */
  saved: boolean;
}

/** The links a shared world has. */
export interface ShareLinks {
  world: string;
  /** Anyone with it can sculpt. */
  edit: string;
  /** Anyone with it can watch. */
  view: string;
}

/** A started instance. Every promise rejects with one sentence (an `Error`). */
export interface StrataHandle {
  /** Frees its GPU memory, canvas and listeners; rejects every promise still waiting on it. */
  destroy(): void;
  /** Moves the camera (degrees); throws on a bad value. */
  setCamera(camera: { position?: Numbers<[number, number, number]>; look?: Numbers<[number, number]> }): void;
  /** New generation parameters (one left out takes its default: seed 7, density "terrain"); rejects once the world has edits. */
  setParams(params: { seed?: number | string; density?: string }): Promise<void>;
  /** Chooses the brush; throws on a bad one. */
  setBrush(brush: Brush): void;
  /** Applies scripted strokes; resolves once they show. */
  applyStrokes(strokes: Stroke[]): Promise<void>;
  /** Shares the world through the Strata server that served this page. */
  share(): Promise<ShareLinks>;
  /** The next frame's terrain view as a PNG. */
  screenshot(): Promise<Blob>;
  /** With `storage: "browser"`: asks the tab that edits this world to hand it over. */
  takeOver(): Promise<void>;
  /** With `storage: "browser"`: goes on with the world as shown, as a new world of its own. */
  openCopy(): Promise<void>;
  /** The world as a `.strata` file. */
  save(): Promise<Blob>;
  /** Opens a `.strata` file in place of the world; refused over unsaved edits unless `discard`. */
  load(file: Blob | ArrayBuffer | Uint8Array, options?: { discard?: boolean }): Promise<void>;
  /** The query string (without `?`) of a link that reproduces this view. */
  viewQuery(): string;
  /** The latest figures. */
  stats(): Stats;
}

export type ProgressDetail =
  | { phase: 'download'; loaded: number; total: number }
  /** `covered`: the whole view is drawn, coarse where its detail is still coming. */
  | { phase: 'build'; chunks: number; queued: number; triangles: number; covered: boolean };

export interface ReadyDetail {
  chunks: number;
  triangles: number;
  /** Since the instance started (after the wasm arrived). */
  ms: number;
}

export interface EditDetail {
  edits: number;
  undoSteps: number;
  redoSteps: number;
}

export interface ErrorDetail {
  /** One sentence for the person. */
  message: string;
}

/** What `bench: "mesh"` measured; `figures` once it has finished. */
export interface BenchDetail {
  done: number;
  of: number;
  figures: {
    adapter: string;
    backend: string;
    chunkCells: number;
    batch: number;
    batches: number;
    msPerChunk: number;
    cellsPerSecond: number;
    pipelineCreateMs: number;
    firstBatchMs: number;
    trianglesPerChunk: number;
    verticesPerTriangle: number;
  } | null;
}

export interface SharePeer {
  id: number;
  name: string;
  position: [x: number, y: number, z: number] | null;
}

/** A shared world's connection. */
export interface ShareDetail {
  /** In words, e.g. "live, 3 here". */
  state: string;
  live: boolean;
  /** Strokes sent and not yet acknowledged. */
  waiting: number;
  access: 'edit' | 'view';
  revision: number | null;
  peers: SharePeer[];
  message: string | null;
}

export interface PeerDetail {
  kind: 'join' | 'leave';
  id: number;
  name: string;
}

/** Someone else's edit arrived; `by` names them ("someone on another server" for those elsewhere). */
export interface RemoteEditDetail {
  revision: number;
  by: string[];
  chunks: number;
}

/** The events an instance sends on its element. */
export interface StrataEventMap {
  progress: CustomEvent<ProgressDetail>;
  ready: CustomEvent<ReadyDetail>;
  stats: CustomEvent<Stats>;
  edit: CustomEvent<EditDetail>;
  error: CustomEvent<ErrorDetail>;
  bench: CustomEvent<BenchDetail>;
  share: CustomEvent<ShareDetail>;
  peer: CustomEvent<PeerDetail>;
  'remote-edit': CustomEvent<RemoteEditDetail>;
}

/** Starts Strata inside `element`; rejects with one sentence (also an `error` event). */
export function mount(element: HTMLElement, options?: StrataOptions): Promise<StrataHandle>;

/** Strata's own page: the URL's parameters, and the world kept in this browser. */
export function mountPage(element: HTMLElement): Promise<StrataHandle>;

/**
 * `<strata-terrain>`: its attributes are the options (`base-url` for baseUrl), reflected as
 * these properties; each reads back as the attribute's text.
 */
export class StrataTerrain extends HTMLElement {
  /** The instance's handle once it runs, else null. */
  readonly handle: StrataHandle | null;
  /** Resolves to the handle once the instance runs (null if it could not start). */
  readonly started: Promise<StrataHandle | null>;
  get seed(): string | null;
  set seed(v: StrataOptions['seed'] | null);
  get density(): string | null;
  set density(v: StrataOptions['density'] | null);
  get quality(): string | null;
  set quality(v: StrataOptions['quality'] | null);
  get radius(): string | null;
  set radius(v: StrataOptions['radius'] | null);
  get levels(): string | null;
  set levels(v: StrataOptions['levels'] | null);
  get position(): string | null;
  set position(v: StrataOptions['position'] | null);
  get look(): string | null;
  set look(v: StrataOptions['look'] | null);
  get storage(): string | null;
  set storage(v: StrataOptions['storage'] | null);
  get panel(): string | null;
  set panel(v: StrataOptions['panel'] | null);
  get renderScale(): string | null;
  set renderScale(v: StrataOptions['render-scale'] | null);
  get memory(): string | null;
  set memory(v: StrataOptions['memory'] | null);
  get bench(): string | null;
  set bench(v: StrataOptions['bench'] | null);
  get world(): string | null;
  set world(v: StrataOptions['world'] | null);
  get baseUrl(): string | null;
  set baseUrl(v: StrataOptions['baseUrl'] | null);
  addEventListener<K extends keyof StrataEventMap>(type: K, listener: (this: StrataTerrain, ev: StrataEventMap[K]) => unknown, options?: boolean | AddEventListenerOptions): void;
  addEventListener<K extends keyof HTMLElementEventMap>(type: K, listener: (this: StrataTerrain, ev: HTMLElementEventMap[K]) => unknown, options?: boolean | AddEventListenerOptions): void;
  addEventListener(type: string, listener: EventListenerOrEventListenerObject, options?: boolean | AddEventListenerOptions): void;
  removeEventListener<K extends keyof StrataEventMap>(type: K, listener: (this: StrataTerrain, ev: StrataEventMap[K]) => unknown, options?: boolean | EventListenerOptions): void;
  removeEventListener<K extends keyof HTMLElementEventMap>(type: K, listener: (this: StrataTerrain, ev: HTMLElementEventMap[K]) => unknown, options?: boolean | EventListenerOptions): void;
  removeEventListener(type: string, listener: EventListenerOrEventListenerObject, options?: boolean | EventListenerOptions): void;
}

declare global {
  interface HTMLElementTagNameMap {
    'strata-terrain': StrataTerrain;
  }
}
