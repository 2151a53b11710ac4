// The lifetime of one rendered page: polling loops and plots registered here stop and are
// released when the route changes, so a page never updates a view that is gone.

export class PageScope {
  constructor() {
    this.alive = true;
    this.timers = new Set();
    this.plots = new Set();
    this.cleanups = [];
  }

  // Calls fn now and then every `ms` after each call settles, while the page lives. A hidden
  // tab skips ticks. fn may return false to stop its loop (e.g. when a job has finished).
  every(ms, fn) {
    const tick = async () => {
      if (!this.alive) return;
      let again = true;
      if (!document.hidden) {
        try {
          again = (await fn()) !== false;
        } catch (err) {
          this.onError(err);
        }
      }
      if (again && this.alive) {
        const t = setTimeout(() => {
          this.timers.delete(t);
          tick();
        }, ms);
        this.timers.add(t);
      }
    };
    tick();
  }

  // Registers a Plotly div for Plotly.purge at the end of the page.
  plot(div) {
    this.plots.add(div);
    return div;
  }

  // Registers a function to run when the page goes away.
  onDispose(fn) {
    this.cleanups.push(fn);
  }

  // Where errors of polling loops go; main.js points it at the page's error line.
  onError(err) {
    console.warn(err);
  }

  dispose() {
    this.alive = false;
    for (const t of this.timers) clearTimeout(t);
    this.timers.clear();
    for (const div of this.plots) window.Plotly.purge(div);
    this.plots.clear();
    for (const fn of this.cleanups) fn();
    this.cleanups = [];
  }
}
