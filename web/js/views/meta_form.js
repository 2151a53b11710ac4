// Name, notes and tags of a sweep or a job: shown under the title, and a small form that
// PATCHes them (PATCH /sweeps/{id}, /jobs/{id}); the API's validation message (e.g. field
// "tags[1]") appears next to the field it names.
import * as api from "../api.js";
import { h, replace } from "../dom.js";
import { field, onSubmit, submitRow } from "../forms.js";

// "paper, lr-scan  v2" → ["paper", "lr-scan", "v2"]; the server checks the syntax.
export function parseTags(text) {
  return String(text || "").split(/[\s,]+/).filter(Boolean);
}

// A list of tags as small labels; with `href(tag)` each one is a link (e.g. the tag filter).
export function tagList(tags, href) {
  if (!Array.isArray(tags) || !tags.length) return null;
  return h("span", { class: "tags" }, tags.map((t) => href
    ? h("a", { class: "tag", href: href(t), dataset: { tag: t } }, t)
    : h("span", { class: "tag", dataset: { tag: t } }, t)));
}

// kind: "sweep" or "job"; path: the resource ("/sweeps/3"); tagHref: where a tag links to.
export function metaPanel(scope, { kind, path, tagHref, onSaved }) {
  const tags = h("div", { class: "meta-tags", id: `${kind}-tags` });
  const notes = h("p", { class: "meta-notes", id: `${kind}-notes` });
  const edit = h("button", { type: "button", class: "secondary", id: `${kind}-meta-edit`,
                             "aria-expanded": "false" }, "Edit name, notes and tags");
  const name = h("input", { name: "name", type: "text", maxlength: 100, autocomplete: "off" });
  const notesInput = h("textarea", { name: "notes", rows: 3 });
  const tagsInput = h("input", { name: "tags", type: "text", autocomplete: "off", spellcheck: "false" });
  const cancel = h("button", { type: "button", class: "secondary" }, "Cancel");
  const form = h("form", { class: "card form-grid meta-form", id: `${kind}-meta-form`, novalidate: true,
                           hidden: true, "aria-label": `Name, notes and tags of the ${kind}` },
    field({ label: "Name", field: "name", input: name }),
    field({ label: "Tags", field: "tags", input: tagsInput,
            hint: "separated by commas or spaces; each starts with a letter or digit, then letters, digits, . _ : - (32 at most)" }),
    h("div", { class: "wide" }, field({ label: "Notes", field: "notes", input: notesInput })),
    submitRow("Save"));
  form.querySelector(".submit-row").insertBefore(cancel, form.querySelector(".form-busy"));
  const el = h("div", { class: "meta" }, h("div", { class: "meta-row" }, tags, edit), notes, form);

  let current = null;
  const fill = () => {
    name.value = current?.name || "";
    notesInput.value = current?.notes || "";
    tagsInput.value = (current?.tags || []).join(", ");
  };
  const open = (yes) => {
    form.hidden = !yes;
    edit.setAttribute("aria-expanded", String(yes));
    if (yes) {
      fill();
      name.focus();
    }
  };
  edit.addEventListener("click", () => open(form.hidden));
  cancel.addEventListener("click", () => {
    for (const e of form.querySelectorAll(".field-error, .form-error")) e.textContent = "";
    open(false);
    edit.focus();
  });
  onSubmit(form, async () => {
    // Only what changed is sent.
    const body = {};
    if (name.value.trim() !== (current?.name || "")) body.name = name.value.trim();
    if (notesInput.value !== (current?.notes || "")) body.notes = notesInput.value;
    const tagsNow = parseTags(tagsInput.value);
    if (tagsNow.join("\u0000") !== (current?.tags || []).join("\u0000")) body.tags = tagsNow;
    if (Object.keys(body).length) {
      const updated = await api.patch(path, body);
      panel.update(updated);
      if (onSaved) onSaved(updated);
    }
    open(false);
  });

  const panel = {
    el,
    update(obj) {
      current = obj;
      const list = tagList(obj?.tags, tagHref);
      const key = (obj?.tags || []).join("\u0000");
      if (tags.dataset.key !== key || !tags.childNodes.length) {
        tags.dataset.key = key;
        replace(tags, list || h("span", { class: "muted" }, "no tags"));
      }
      if (notes.textContent !== (obj?.notes || "")) notes.textContent = obj?.notes || "";
      notes.hidden = !obj?.notes;
    },
  };
  scope.onDispose(() => { current = null; });
  return panel;
}
