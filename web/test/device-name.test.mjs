// A device in a person's words (device-name.js) and the calibration panel's lines that name it.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { deviceLabel, shortDeviceId } from '../src/device-name.js';
import { appliedText, detailsText } from '../src/calibration-panel.js';

const ID = 'usb-2341-0043-95530343834351A0B1';
const BOARD = { id: ID, name: 'Arduino Uno' };

test('a USB identity is shortened to the end of its serial number, any other id kept', () => {
  assert.equal(shortDeviceId(ID), 'usb-2341-0043-…A0B1');
  assert.equal(shortDeviceId('usb-2341-0043-A1B2'), 'usb-2341-0043-A1B2'); // short enough as it is
  assert.equal(shortDeviceId('ttyACM0'), 'ttyACM0');
  assert.equal(shortDeviceId('sim:calibrate'), 'sim:calibrate');
});

test("the board's name goes with its own id only, the whole id for titles", () => {
  assert.equal(deviceLabel(ID, BOARD), 'Arduino Uno (usb-2341-0043-…A0B1)');
  assert.equal(deviceLabel(ID, BOARD, true), `Arduino Uno (${ID})`);
  assert.equal(deviceLabel('usb-2341-0043-OTHERBOARD1', BOARD), 'usb-2341-0043-…ARD1'); // another device: no name
  assert.equal(deviceLabel(ID, null), 'usb-2341-0043-…A0B1');
});

test('the calibration panel names the device by its board name', () => {
  const cal = { device: ID, created_unix_s: 1798110000, gyro: true, accel: false, mag: false, mounting: '',
    heading_offset_deg: null, mag_quality: null };
  const name = (id) => deviceLabel(id, BOARD);
  assert.equal(appliedText(cal, undefined, [], name),
    'applied to this run: device Arduino Uno (usb-2341-0043-…A0B1), saved 2026-12-24 11:00 UTC: gyro');
  assert.equal(appliedText(null, cal, [], name), 'applied to this run: none (the saved calibration of device '
    + 'Arduino Uno (usb-2341-0043-…A0B1) from 2026-12-24 11:00 UTC is kept)');
  assert.match(detailsText(cal, name), /^device Arduino Uno \(usb-2341-0043-…A0B1\) · created /);
  assert.match(detailsText(cal), new RegExp(`^device ${ID} · `)); // (no names known: the id)
});
