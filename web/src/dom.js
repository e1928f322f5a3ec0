// The page's one small element builder, for the panels and charts that build their own DOM.

/** A `tag` element with attributes (`text`: its text, `hidden`: the property; any other: an attribute)
 * and children (nodes or strings). */
export function h(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') node.textContent = v;
    else if (k === 'hidden') node.hidden = Boolean(v);
    else node.setAttribute(k, v);
  }
  node.append(...children);
  return node;
}
