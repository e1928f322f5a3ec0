// The toasts the gateway's messages cause (DashboardState.note: one per topic), in wording.js's words.

import { ackText, errorText, sourceText, protocolMismatchText } from '../wording.js';

export const notesReducer = {
  hello(st, h) {
    if (h.protocol !== 1) st.note('error', protocolMismatchText(h.protocol));
  },
  status(st, m) {
    const said = sourceText(m.state, m.detail);
    if (said) st.note('info', said, 'source');
  },
  ack(st, m) {
    const said = ackText(m);
    if (said) st.note('info', said.text, said.topic);
  },
  error(st, m) {
    st.note('error', errorText(m), 'refused');
  },
};
