// window.imuscope: what the browser tests (and a console user) read from the page and do to it. The
// return shapes are what tests/test_*_browser.py rely on; the page's parts come from main.js.

import { wireArrayFromThreeQuaternion } from './frames.js';

/**
 * @param {object} parts  the page's objects (state, view, board, charts, readouts, connection, ghost,
 *   controls, health, calibration, recordings, timeline, profile) and its frame figures
 *   (fps(), frameBudget(), resetFrameBudget(), drawnView(), shownSeq())
 */
export function installTestHooks(parts) {
  const { state, view, board, charts, connection, ghost, controls, calibration, recordings, timeline } = parts;
  window.imuscope = {
    /** [w, x, y, z] of the rendered board object now (its quaternion inside the ENU root). */
    boardQuaternion: () => wireArrayFromThreeQuaternion(board.quaternion),
    /** Frames rendered in the last second. */
    fps: () => parts.fps(),
    /** Since resetFrameBudget(): fps, frames per whole second, ms of JavaScript per frame by part, and the
     * 3D view's own drawing (view_3d: {mode 'worker' | 'page', software, render_scale, frames, fps, ms_per_drawn_frame}). */
    frameBudget: () => parts.frameBudget(),
    resetFrameBudget: () => parts.resetFrameBudget(),
    /** What the 3D view shows, as drawn where it draws (the render worker's own copy of the board): see
     * Scene3D.drawnReport() (sent_id, shown_id, picture_size, board_q, ghost_q, labels, frames, ...). */
    drawnView: () => parts.drawnView(),
    samplesReceived: () => state.samplesReceived,
    lastSeq: () => state.lastSeq,
    /** seq of the sample currently shown by the 3D view. */
    shownSeq: () => parts.shownSeq(),
    droppedSamples: () => state.dropped,
    connectionState: () => state.link.connection,
    /** The link to the gateway: {state: 'ok' | 'unreachable' | 'invalid', since_ms (wall clock) | null, what}. */
    reach: () => ({ state: state.link.reach.state, since_ms: Number.isFinite(state.link.reach.sinceMs) ? state.link.reach.sinceMs : null,
      what: state.link.reach.what }),
    sampleRate: () => state.rateHz,
    /** Copy of the newest sample's decoded fields. */
    latest: () => ({
      seq: state.seq, t: state.t, rx: state.rx, q: [...state.q], euler_deg: { ...state.euler },
      accel_mps2: [...state.accel], gyro_radps: [...state.gyro], mag_uT: [...state.mag],
    }),
    hello: () => state.link.hello,
    chartSetDataCalls: () => charts.setDataCalls,
    tare: () => connection.send({ type: 'tare' }),
    untare: () => connection.send({ type: 'untare' }),
    resetView: () => view.resetView(),
    /** Your own object shown in place of the board: {name, format, triangles, forward, up}, or null. */
    object: () => parts.objectPanel.describe(),
    /** Resolves once the object kept in this browser (if any) is shown. */
    objectRestored: () => parts.objectPanel.restored.then(() => parts.objectPanel.describe()),
    /** Turns your object: which of the file's axes is forward (sensor x) and up (sensor z). */
    turnObject: (forward, up) => parts.objectPanel.turn(forward, up),
    /** [w, x, y, z] of the ghost board (compare filter), or null when it is hidden. */
    ghostQuaternion: () => ghost.quaternion(),
    /** Angle between the two filters from the newest sample (deg), null when not comparing. */
    compareAngle: () => (state.config.compare !== null && Number.isFinite(state.compared.angleDeg) ? state.compared.angleDeg : null),
    /** Current filter / comparison / saved calibration summary, as the gateway last said. */
    config: () => ({ filters: state.config.filters, filter: state.config.filter, compare: state.config.compare, calibration: state.config.calibration }),
    setFilter: (name) => controls.setFilter(name),
    setCompare: (name) => controls.setCompare(name ?? null),
    /** Filter health as shown: {mode, accel_rejected, mag_disturbed, at_rest, gyro_bias_dps} (null parts when unknown). */
    health: () => ({
      mode: state.health.mode, accel_rejected: state.health.has ? state.health.accelRejected : null,
      mag_disturbed: state.health.has ? state.health.magDisturbed : null, at_rest: state.health.has ? state.health.atRest : null,
      gyro_bias_dps: state.health.gyroBiasDps.every(Number.isFinite) ? [...state.health.gyroBiasDps] : null,
    }),
    /** Calibration run: {state, step, progress, message, quality, summary}. */
    calibrationRun: () => {
      const c = state.cal;
      return { state: c.state, step: c.step, progress: c.progress, message: c.message, quality: c.quality, summary: c.summary };
    },
    /** Points drawn in the calibration panel's sweep view now (0 while the panel / the view is hidden). */
    calibrationPoints: () => calibration.pointsShown(),
    openCalibration: (open = true) => calibration.setOpen(open),
    calibrate: (action, step) => connection.send(action === 'start' ? { type: 'calibrate', action, step } : { type: 'calibrate', action }),
    /** The running recording as shown: {state, name, format, durationS, rows, bytes, markers, error}. */
    recording: () => {
      const r = state.recording;
      return { state: r.state, name: r.name, format: r.format, durationS: r.durationS, rows: r.rows, bytes: r.bytes,
        markers: r.markers, error: r.error };
    },
    openRecordings: (open = true) => recordings.setOpen(open),
    /** Deletes a recording without asking (the button asks first). */
    deleteRecording: (name) => recordings.remove(name, true),
    /** The replay's timeline as the gateway last said ({state, t_s, start_s, end_s, speed, loop}), null if no replay. */
    timeline: () => (state.replay.timeline ? { ...state.replay.timeline } : null),
    /** Sends a replay_control ({action, t_s | speed | loop}). */
    replayControl: (fields) => timeline.send(fields),
    /** The replay's markers as the page has them ({name, t_s, recording_s}). */
    markers: () => state.markers.list.map((m) => ({ ...m })),
    /** What the chart's cursor shows ({t_s, values: {column: value}}), null when it is off the chart. */
    cursorValues: (id) => charts.cursorValues(id),
    /** Client coordinates of time t on chart id (hover there to put the cursor on it). */
    chartPoint: (id, tS) => charts.pointAt(id, tS),
    /** What chart id plots now: {t_s: [...], values: {column: [...]}}, or null. */
    chartData: (id) => charts.shownData(id),
    /** The charts' zoomed time range [min, max] s, or null. */
    chartZoom: () => (charts.zoom ? [...charts.zoom] : null),
    resetChartZoom: () => charts.resetZoom(),
    disconnect: () => connection.stop(),
    connect: () => { if (connection.stopped) connection.start(); },
    // for debugging in the console
    _internals: { state, view, board, charts, readouts: parts.readouts, connection, ghost, controls, health: parts.health,
      calibration, recordings, timeline, profile: parts.profile },
  };
}
