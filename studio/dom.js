// The page's elements: look-up by id and the two kinds of element the side panel and the file
// list build by hand (a button, a table cell).

export const $ = (id) => document.getElementById(id);

// A button; attrs: testid (data-testid), class, action (data-action: what the wiring in
// studio.js does on a click, below a list's element), key (data-key: what it does it to),
// anything else as an attribute. onclick may be left out when an action names it.
export function button(text, attrs, onclick) {
  const b = document.createElement('button');
  b.type = 'button'; b.textContent = text;
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'testid') b.dataset.testid = v;
    else if (k === 'class') b.className = v;
    else if (k === 'action' || k === 'key') b.dataset[k] = v;
    else b.setAttribute(k, v);
  }
  // a symbol (×) is no name for a screen reader: its title is
  if (!/[A-Za-z]/.test(text) && attrs && attrs.title && !attrs['aria-label']) b.setAttribute('aria-label', attrs.title);
  if (onclick) b.addEventListener('click', onclick);
  return b;
}

export function td(text, cls) {
  const c = document.createElement('td');
  if (text instanceof Node) c.appendChild(text); else c.textContent = text;
  if (cls) c.className = cls;
  return c;
}
