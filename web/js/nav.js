// Navigation between hash routes, for pages that move on after an action (e.g. a submitted
// sweep opens its own page).

// Goes to a route like "#/sweeps/3"; re-renders when it is already the current one.
export function go(hash) {
  if (location.hash === hash) window.dispatchEvent(new HashChangeEvent("hashchange"));
  else location.hash = hash;
}

// The hash route of a sweep, a job or a dataset.
export const sweepHref = (id) => `#/sweeps/${encodeURIComponent(String(id))}`;
export const jobHref = (id) => `#/jobs/${encodeURIComponent(String(id))}`;
export const datasetHref = (id) => `#/datasets/${encodeURIComponent(String(id))}`;
