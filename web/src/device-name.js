// A device as a person knows it: `Arduino Uno (usb-2341-0043-…A0B1)` where the gateway names the board
// (config.board: {id, name}, the OS's name of the USB device), else the device's id as it is. Panels
// show the short form and keep the whole id in the element's title (and so its accessible description).

const USB_ID = /^(usb-[0-9a-f]{4}-[0-9a-f]{4}-)([A-Za-z0-9]+)$/;

/** `usb-2341-0043-…A0B1` for a USB identity with a long serial number (its end tells boards apart);
 * any other id as it is. */
export function shortDeviceId(id) {
  const m = USB_ID.exec(String(id));
  return m && m[2].length > 6 ? `${m[1]}…${m[2].slice(-4)}` : String(id);
}

/** `Arduino Uno (usb-2341-0043-…A0B1)` when `board` ({id, name} | null) is device `id`, else `id`;
 * `whole`: the id unshortened (for titles). */
export function deviceLabel(id, board, whole = false) {
  const shown = whole ? String(id) : shortDeviceId(id);
  return board && board.id === id ? `${board.name} (${shown})` : shown;
}
