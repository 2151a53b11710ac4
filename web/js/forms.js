// Form building blocks with accessible labels, and the placement of the API's validation
// messages ({"error": {"code", "message", "field"}}) next to the field they name.
import { h } from "./dom.js";

let nextId = 0;

// A labelled field. `field` is the API field name it answers for (e.g. "simulator.seed");
// its error line is announced (aria-live) and linked to the input by aria-describedby.
export function field({ label, field: apiField, input, hint }) {
  const id = input.id || `f${++nextId}`;
  input.id = id;
  const errorId = `${id}-error`;
  const hintId = hint ? `${id}-hint` : null;
  input.setAttribute("aria-describedby", [hintId, errorId].filter(Boolean).join(" "));
  return h("div", { class: "field", dataset: { field: apiField } },
           h("label", { for: id }, label), input,
           hint ? h("small", { class: "hint", id: hintId }, hint) : null,
           h("span", { class: "field-error", id: errorId, "aria-live": "polite" }));
}

// A group of checkboxes or radio buttons in a fieldset with a legend.
export function choices({ legend, field: apiField, type, name, options, checked }) {
  const set = h("fieldset", { class: "field choices", dataset: { field: apiField } },
                h("legend", {}, legend));
  const errorId = `${name}-error-${++nextId}`;
  const row = h("div", { class: "choice-row" });
  for (const option of options) {
    const value = typeof option === "string" ? option : option.value;
    const text = typeof option === "string" ? option : option.label;
    const box = h("input", { type, name, value, checked: checked.includes(value),
                             "aria-describedby": errorId });
    row.append(h("label", { class: "choice" }, box, " ", text));
  }
  set.append(row, h("span", { class: "field-error", id: errorId, "aria-live": "polite" }));
  return set;
}

// The checked values of a choices() group.
export function checkedValues(form, name) {
  return [...form.querySelectorAll(`input[name="${name}"]:checked`)].map((el) => el.value);
}

// Removes every message that showError put in the form.
export function clearErrors(form) {
  for (const el of form.querySelectorAll(".field-error, .form-error")) el.textContent = "";
  for (const el of form.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
}

// Candidate field names, most specific first: "simulator.per_condition[1]" gives itself,
// "simulator.per_condition.1", "simulator.per_condition" and "simulator". JSON pointers
// ("/simulator/seed") are read as dotted names.
export function fieldCandidates(name) {
  if (!name) return [];
  const dotted = String(name).replace(/^\//, "").replace(/\//g, ".").replace(/\[(\w+)\]/g, ".$1");
  const parts = dotted.split(".").filter(Boolean);
  const out = [String(name)];
  for (let n = parts.length; n > 0; n--) out.push(parts.slice(0, n).join("."));
  return [...new Set(out)];
}

// Shows an API error next to the field it names (or at the form's foot when no field
// matches), marks the input invalid and moves the focus there. Returns the message element.
export function showError(form, err) {
  const message = err.message || String(err);
  for (const name of fieldCandidates(err.field)) {
    const wrap = [...form.querySelectorAll("[data-field]")].find((el) => el.dataset.field === name);
    if (!wrap) continue;
    const line = wrap.querySelector(".field-error");
    line.textContent = message;
    const input = wrap.querySelector("input, select, textarea");
    if (input) {
      input.setAttribute("aria-invalid", "true");
      input.focus();
    }
    return line;
  }
  const line = form.querySelector(".form-error");
  line.textContent = err.field ? `${err.field}: ${message}` : message;
  return line;
}

// The form's foot: submit button plus the form-level error line.
export function submitRow(label) {
  return h("div", { class: "submit-row" }, h("button", { type: "submit" }, label),
           h("span", { class: "form-busy", "aria-live": "polite" }),
           h("p", { class: "form-error", role: "alert" }));
}

// Runs submit(form) with the button disabled and a busy note; shows its error if it rejects.
export function onSubmit(form, submit) {
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    clearErrors(form);
    const button = form.querySelector("button[type=submit]");
    const busy = form.querySelector(".form-busy");
    button.disabled = true;
    busy.textContent = "working…";
    try {
      await submit(form);
    } catch (err) {
      showError(form, err);
    } finally {
      button.disabled = false;
      busy.textContent = "";
    }
  });
}

// The Idempotency-Key of a form's creating POST: the same while the form is unchanged, so that a
// submit sent again after a lost answer makes nothing twice; a new one once the form is edited
// or the POST succeeded (done()).
export function idempotencyKeys(form) {
  let key = null;
  form.addEventListener("input", () => { key = null; });
  return {
    current() {
      key = key || newKey();
      return key;
    },
    done() { key = null; },
  };
}

function newKey() {
  if (crypto.randomUUID) return crypto.randomUUID();
  return `${Date.now()}-${Math.random().toString(16).slice(2)}`;
}

// A client-side error shaped like the API's, for input that cannot even be sent.
export function clientError(field, message) {
  const err = new Error(message);
  err.field = field;
  return err;
}
