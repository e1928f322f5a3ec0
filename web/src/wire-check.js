// Every message from the wire (the gateway's /ws, a broker's topics) is checked against the protocol's
// rules before anything reads it: types, ranges, closed shapes, array lengths (wire-schema.js, generated
// from protocol/v1/messages.schema.json). JSON has no NaN, but 1e400 parses to Infinity: every number,
// also inside what the schema leaves open (link counters, qualities), is a finite one. checkMessage
// says what is wrong in plain words, or null.

import { WIRE_DEFS } from './wire-schema.js';

const REF = '#/$defs/';
const OPEN = {}; // the rule of what the schema leaves open: any JSON value, its numbers finite

function typeOk(type, v) {
  switch (type) {
    case 'null': return v === null;
    case 'boolean': return typeof v === 'boolean';
    case 'string': return typeof v === 'string';
    case 'number': return typeof v === 'number' && Number.isFinite(v);
    case 'integer': return Number.isInteger(v);
    case 'object': return v !== null && typeof v === 'object' && !Array.isArray(v);
    case 'array': return Array.isArray(v);
    default: return false;
  }
}

const TYPE_WORDS = { null: 'null', boolean: 'true or false', string: 'text', number: 'a finite number',
  integer: 'a whole number', object: 'an object', array: 'a list' };

function shown(v) {
  if (typeof v === 'number') return String(v);
  if (v === null) return 'null';
  if (Array.isArray(v)) return `a list of ${v.length}`;
  if (typeof v === 'object') return 'an object';
  if (typeof v === 'string') return v.length > 24 ? `text of ${v.length} characters` : JSON.stringify(v);
  return String(v);
}

const codePoints = (s) => Array.from(s).length;

/** A problem found: what is wrong, and where (the path's parts, innermost first: built only on failure). */
const problem = (what) => ({ what, at: [] });
const within = (p, part) => { p.at.push(part); return p; };

/** null when `v` keeps the rules of `node`, else the problem. */
function check(node, v) {
  while (node.$ref) node = WIRE_DEFS[node.$ref.slice(REF.length)];
  if (typeof v === 'number' && !Number.isFinite(v)) return problem(`is ${v}, not a finite number`); // (anywhere, open objects too)
  const type = node.type;
  if (type !== undefined) {
    const ok = typeof type === 'string' ? typeOk(type, v) : type.some((t) => typeOk(t, v));
    if (!ok) return problem(`is ${shown(v)}, not ${[].concat(type).map((t) => TYPE_WORDS[t]).join(' or ')}`);
  }
  if (node.const !== undefined && v !== node.const) return problem(`is ${shown(v)}, not ${shown(node.const)}`);
  if (node.enum && !node.enum.includes(v)) return problem(`is ${shown(v)}, not one of ${node.enum.join(', ')}`);
  if (typeof v === 'number') {
    if (node.minimum !== undefined && v < node.minimum) return problem(`is ${v}, below ${node.minimum}`);
    if (node.maximum !== undefined && v > node.maximum) return problem(`is ${v}, above ${node.maximum}`);
    if (node.exclusiveMinimum !== undefined && v <= node.exclusiveMinimum) return problem(`is ${v}, not above ${node.exclusiveMinimum}`);
    if (node.exclusiveMaximum !== undefined && v >= node.exclusiveMaximum) return problem(`is ${v}, not below ${node.exclusiveMaximum}`);
  } else if (typeof v === 'string') {
    if (node.maxLength !== undefined && v.length > node.maxLength && codePoints(v) > node.maxLength) {
      return problem(`is longer than ${node.maxLength} characters`);
    }
    if (node.minLength !== undefined && codePoints(v) < node.minLength) return problem(`is shorter than ${node.minLength} characters`);
  } else if (Array.isArray(v)) {
    if (node.maxItems !== undefined && v.length > node.maxItems) return problem(`has ${v.length} items, more than ${node.maxItems}`);
    if (node.minItems !== undefined && v.length < node.minItems) return problem(`has ${v.length} items, fewer than ${node.minItems}`);
    const items = node.items || OPEN;
    for (let i = 0; i < v.length; i++) {
      const p = check(items, v[i]);
      if (p) return within(p, `[${i}]`);
    }
  } else if (v !== null && typeof v === 'object') {
    const p = checkObject(node, v);
    if (p) return p;
  }
  if (node.anyOf) {
    let first = null;
    for (const branch of node.anyOf) {
      const p = check(branch, v);
      if (!p) return null;
      first = first || p;
    }
    return first;
  }
  if (node.oneOf) {
    let passing = 0;
    for (const branch of node.oneOf) if (!check(branch, v)) passing++;
    if (passing !== 1) return problem(`is ${passing ? 'more than one' : 'none'} of the kinds it may be`);
  }
  return null;
}

function checkObject(node, v) {
  const props = node.properties || {};
  if (node.required) {
    for (const key of node.required) if (!Object.hasOwn(v, key)) return within(problem('is missing'), `.${key}`);
  }
  for (const key in v) {
    if (!Object.hasOwn(v, key)) continue;
    if (node.propertyNames) {
      const p = check(node.propertyNames, key);
      if (p) return within(p, ` (the name ${JSON.stringify(key.slice(0, 24))})`);
    }
    const rule = Object.hasOwn(props, key) ? props[key] : node.additionalProperties;
    if (rule === false) return within(problem('is not part of the protocol'), `.${key.slice(0, 40)}`);
    const p = check(rule && rule !== true ? rule : OPEN, v[key]); // (an open object's values: finite numbers)
    if (p) return within(p, `.${key}`);
  }
  return null;
}

/** What is wrong with a message the gateway sent (its `type` names its rules), or null. A type the
 * protocol does not know is no message of it (null as well: the dispatcher has nothing for it). */
export function checkMessage(msg) {
  if (msg === null || typeof msg !== 'object' || Array.isArray(msg)) return `the message is ${shown(msg)}, not an object`;
  if (typeof msg.type !== 'string') return `the message's type is ${shown(msg.type)}`;
  if (!/^[a-z]/.test(msg.type) || !Object.hasOwn(WIRE_DEFS, msg.type)) return null;
  const p = check(WIRE_DEFS[msg.type], msg);
  if (!p) return null;
  const where = p.at.reverse().join('').replace(/^\./, '');
  return `${msg.type}: ${where || 'the message'} ${p.what}`;
}
