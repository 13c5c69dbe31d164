// Saving what the page made (a frame, a result, a CSV) as a file: a blob: link, clicked.

export function save(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

/** A file-name-safe form of `text`. */
export function safeName(text, max = 60) {
  return String(text || "").replace(/[^A-Za-z0-9_.-]+/g, "_").slice(0, max);
}
