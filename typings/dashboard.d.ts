// Types for TypeScript's checker over the dashboard (tsconfig.json, run by tests/test_lint.py):
// the shapes its modules share and the vendored uPlot global. Only the checker reads this file;
// nothing here is served or shipped.

interface Window {
  /** web/vendor/uplot/uPlot.iife.min.js, which index.html loads as a global; typed by the npm
   * package of the same version (package.json). */
  uPlot: typeof import("uplot");
}

/** Who is signed in: GET /api/v1/auth/me. */
interface Me {
  kind: "user" | "token";
  name: string;
  role: "admin" | "clinician" | "viewer" | null;
  scopes: string[];
}

/** What every view gets: the dashboard's context, and the page's AbortSignal (aborted when the
 * page is left, even mid-render). */
interface ViewContext {
  me: Me | null;
  refreshController: () => Promise<void>;
  signedIn: (answer: { csrf_token: string }) => Promise<void>;
  signal: AbortSignal;
}

/** A page of the dashboard: renders into main from the route's captured parts; may return its
 * cleanup, called when the page is left. */
type View = (main: HTMLElement, params: string[], ctx: ViewContext) =>
  Promise<(() => void) | void>;

/** A view that renders at once (the sign-in page). */
type ImmediateView = (main: HTMLElement, params: string[], ctx: ViewContext) =>
  (() => void) | void;

/** One curve of a chart: its legend label, values (n,) on the chart's time axis, its colour and
 * uPlot's dash pattern (dashed: commanded or captured). */
interface Series {
  label: string;
  values: (number | null)[];
  colour: string;
  dash?: number[];
}
