// The daemon's page: submit, watch, and look at a finished job. Every call
// goes to this daemon with the page's cookie (HttpOnly, SameSite=Strict, set
// from the token URL) and an X-Pare-Client header, which the daemon asks of
// every state-changing request so that a cross-site form cannot submit.
import { Viewer } from './viewer.js';

const $ = (id) => document.getElementById(id);
const state = { options: [], selected: null, file: null, doneSeenAt: {}, watched: new Set(), viewer: null };
window.__pare = { events: [] };  // for the browser test and for curious users: what happened when

async function api(path, init = {}) {
  init.headers = Object.assign({ 'X-Pare-Client': 'page' }, init.headers || {});
  init.credentials = 'same-origin';
  const res = await fetch(path, init);
  if (res.status === 401) {
    document.body.innerHTML = '<p style="padding:2em">The session has no token: open the URL that ' +
      '<code>pare serve</code> printed, or run <code>pare open</code>.</p>';
    throw new Error('401');
  }
  return res;
}

async function json(path, init) {
  const res = await api(path, init);
  const body = await res.json();
  if (!res.ok) throw new Error(body.error || `HTTP ${res.status}`);
  return body;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v; else if (k.startsWith('on')) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// ---- the form, built from GET /options (the table the CLI and the validator use)
async function buildForm() {
  state.options = (await json('/options')).filter((o) => o.daemon);
  const table = $('options');
  for (const o of state.options) {
    let input;
    if (o.type === 'flag') {
      input = el('input', { type: 'checkbox', id: `opt-${o.name}` });
      if (o.default === 'true') input.checked = true;
    } else if (o.type === 'number' || o.type === 'integer') {
      input = el('input', { type: 'number', id: `opt-${o.name}`, placeholder: o.default,
                            step: o.type === 'integer' ? '1' : 'any' });
      if (o.min !== undefined) input.min = o.min;
      if (o.max !== undefined) input.max = o.max;
    } else {
      input = el('input', { type: 'text', id: `opt-${o.name}`, placeholder: o.default });
    }
    input.title = o.help;
    table.append(el('tr', {}, el('td', {}, el('label', { for: input.id, title: o.help }, o.name)), el('td', {}, input),
                    el('td', { class: 'unit' }, o.unit), el('td', { class: 'range' }, `${o.range}; default ${o.default}`)));
  }
  // The page measures by default: the report's Hausdorff and topology need it.
  if ($('opt-measure')) $('opt-measure').checked = true;
  const formats = ['ply', 'stl', 'obj', 'drc', 'pdrc', 'glb'];
  for (const f of ['', ...formats]) $('format').append(el('option', { value: f }, f || "the input's"));
}

function chosenOptions() {
  const out = {};
  for (const o of state.options) {
    const input = $(`opt-${o.name}`);
    if (o.type === 'flag') {
      if (input.checked !== (o.default === 'true')) out[o.name] = input.checked;
    } else if (input.value !== '') {
      out[o.name] = o.type === 'number' || o.type === 'integer' ? Number(input.value) : input.value;
    }
  }
  return out;
}

function pickFile(file) {
  state.file = file;
  $('file-name').textContent = file ? `${file.name} (${(file.size / 1048576).toFixed(1)} MiB)` : '';
  if (file) $('path').value = '';
}

async function submit(ev) {
  ev.preventDefault();
  const msg = $('submit-msg');
  const options = chosenOptions();
  const format = $('format').value;
  try {
    let reply;
    if (state.file) {
      const q = new URLSearchParams();
      for (const [k, v] of Object.entries(options)) q.set(k, String(v));
      const name = state.file.name.toLowerCase();
      const ext = name.endsWith('.nii.gz') ? 'nii.gz' : name.split('.').pop();
      if (['ply', 'stl', 'obj', 'drc', 'pdrc', 'glb', 'nii', 'nii.gz', 'nrrd'].includes(ext)) q.set('input_format', ext);
      if (format) q.set('format', format);
      msg.textContent = 'uploading…';
      reply = await json(`/jobs?${q}`, { method: 'POST', body: state.file,
                                         headers: { 'Content-Type': 'application/octet-stream' } });
    } else if ($('path').value.trim()) {
      const body = { input: $('path').value.trim(), options };
      if (format) body.format = format;
      reply = await json('/jobs', { method: 'POST', body: JSON.stringify(body),
                                    headers: { 'Content-Type': 'application/json' } });
    } else {
      msg.textContent = 'drop a file or give a path first';
      return;
    }
    msg.textContent = `queued ${reply.id}`;
    // Watched from the reply on: a job that is done before the next poll would
    // otherwise never be seen queued or running, and so never shown.
    state.watched.add(reply.id);
    window.__pare.events.push({ what: 'submitted', id: reply.id, at: performance.now() });
    pickFile(null);
    await refresh();
  } catch (e) {
    msg.textContent = `refused: ${e.message}`;
  }
}

// ---- the job list, polled
function eta(job) {
  if (job.state !== 'running' || !job.started || !(job.progress > 0) || job.progress >= 100) return '';
  const elapsed = (Date.now() - Date.parse(job.started)) / 1000;
  const left = elapsed * (100 - job.progress) / job.progress;
  return left < 90 ? `${Math.round(left)} s` : `${Math.round(left / 60)} min`;
}

function jobRow(job) {
  const bar = el('div', { class: 'bar' }, el('div', { style: `width:${job.progress}%` }));
  const actions = el('td');
  if (job.state === 'queued' || job.state === 'running')
    actions.append(el('button', { class: 'cancel', onclick: () => cancel(job.id) }, 'cancel'));
  if (job.state === 'done') actions.append(el('button', { class: 'show', onclick: () => select(job.id) }, 'show'));
  if (job.state !== 'queued' && job.state !== 'running')
    actions.append(el('button', { class: 'delete', onclick: () => cancel(job.id) }, 'delete'));
  return el('tr', { 'data-id': job.id, 'data-state': job.state },
    el('td', {}, job.id.slice(0, 8)), el('td', { title: job.input }, job.input.split('/').pop()),
    el('td', { class: `state-${job.state}` }, job.state + (job.error ? `: ${job.error}` : '')),
    el('td', { class: 'stage' }, job.stage || ''), el('td', { class: 'progress' }, bar, el('span', {}, ` ${job.progress.toFixed(1)}%`)),
    el('td', { class: 'eta' }, eta(job)), actions);
}

// A row is rebuilt only when its job's state changes; progress, stage and ETA
// are updated in place, so a button is never swapped out under a click.
function updateRow(row, job) {
  row.querySelector('.stage').textContent = job.stage || '';
  row.querySelector('.progress .bar > div').style.width = `${job.progress}%`;
  row.querySelector('.progress span').textContent = ` ${job.progress.toFixed(1)}%`;
  row.querySelector('.eta').textContent = eta(job);
}

async function refresh() {
  const { jobs } = await json('/jobs');
  const body = $('jobs').tBodies[0];
  const old = new Map([...body.rows].map((r) => [r.dataset.id, r]));
  const rows = jobs.map((j) => {
    const r = old.get(j.id);
    if (r && r.dataset.state === j.state) {
      updateRow(r, j);
      return r;
    }
    return jobRow(j);
  });
  rows.forEach((r, i) => {
    r.classList.toggle('selected', r.dataset.id === state.selected);
    if (body.rows[i] !== r) body.insertBefore(r, body.rows[i] || null);
  });
  while (body.rows.length > rows.length) body.deleteRow(rows.length);
  for (const j of jobs) {
    if (j.state === 'queued' || j.state === 'running') state.watched.add(j.id);
    if (j.state === 'done' && !state.doneSeenAt[j.id]) {
      state.doneSeenAt[j.id] = performance.now();
      window.__pare.events.push({ what: 'done', id: j.id, at: state.doneSeenAt[j.id] });
      // A job that finishes while the page watches it is shown at once.
      if (state.watched.has(j.id) || !state.selected) select(j.id);
    }
  }
}

async function cancel(id) {
  await api(`/jobs/${id}`, { method: 'DELETE' });
  if (state.selected === id) { state.selected = null; $('job-panel').hidden = true; }
  await refresh();
}

// ---- one finished job: its report, downloads and the viewer
const fmt = (x, d = 3) => (typeof x === 'number' ? Number(x.toPrecision(d)).toString() : '–');

function reportRows(job) {
  const r = job.report || {};
  const m = r.measure;
  const topo = (t) => (t ? `${t.components} comp., χ ${t.euler}, ${t.boundary_loops} holes, ` +
                          `${t.non_manifold_edges} non-manifold edges` : '– (submit with measure)');
  return [
    ['triangles in', r.input_triangles], ['triangles out', r.output_triangles], ['ratio', fmt(r.ratio, 4)],
    ['target met', r.target_met === undefined ? '–' : (r.target_met ? 'yes' : 'no')],
    ['Hausdorff', m ? `${fmt(m.hausdorff.symmetric)} mm` : '– (submit with measure)'],
    ['mean distance', m ? `${fmt(m.mean_distance.symmetric)} mm` : '–'],
    ['topology before', topo(m && m.a)], ['topology after', topo(m && m.b)],
    ['seconds', fmt(r.seconds)], ['format', job.format],
  ];
}

async function select(id) {
  state.selected = id;
  const job = await json(`/jobs/${id}`);
  $('job-panel').hidden = false;
  $('job-id').textContent = id;
  $('report').replaceChildren(...reportRows(job).map(([k, v]) => el('tr', {}, el('td', {}, k), el('td', { 'data-key': k }, String(v ?? '–')))));
  const dl = $('downloads');
  dl.replaceChildren(el('span', {}, 'download: '));
  for (const f of ['ply', 'stl', 'obj', 'drc', 'pdrc', 'glb']) {
    const href = f === job.format ? `/jobs/${id}/result` : `/jobs/${id}/download/${f}`;
    dl.append(el('a', { href, download: `${id}.${f}`, class: f === job.format ? 'original' : '' }, f === job.format ? `${f} (as written)` : f));
  }
  if (!state.viewer) state.viewer = new Viewer($('viewer'), onRendered);
  await showView();
}

function onRendered(info) {
  const at = performance.now();
  window.__pare.events.push({ what: 'rendered', view: info.mode, id: state.selected, at });
  window.__pare.rendered = { mode: info.mode, id: state.selected, at };
  window.__pare.snapshot = () => state.viewer.snapshot();
  const notes = [];
  for (const m of info.meta) {
    if (m.decimated_for_display)
      notes.push(`${m.what}: shown decimated for display, ${m.triangles.toLocaleString()} of ` +
                 `${m.source_triangles.toLocaleString()} triangles`);
  }
  $('view-note').textContent = notes.join('; ');
  const err = info.meta.find((m) => m.what === 'error');
  $('legend').hidden = !err;
  if (err) {
    $('legend-mid').textContent = `${fmt(err.scale_mm / 2)} mm`;
    $('legend-max').textContent = `${fmt(err.scale_mm)} mm`;
    $('legend-note').textContent = 'at each result vertex: its distance to the input, or the largest distance of ' +
      `the input's vertices nearest its triangles (where the deleted ones were); largest ${fmt(err.max_mm)} mm, ` +
                                    `mean ${fmt(err.mean_mm)} mm`;
  }
}

async function showView() {
  if (!state.selected) return;
  const mode = document.querySelector('input[name=view]:checked').value;
  try {
    await state.viewer.show(state.selected, mode, { wireframe: $('wireframe').checked, flat: $('flat').checked });
  } catch (e) {
    $('view-note').textContent = `cannot show ${mode}: ${e.message}`;
    window.__pare.events.push({ what: 'view-error', error: e.message, at: performance.now() });
  }
}

async function health() {
  try {
    const h = await json('/health');
    const c = h.jobs || {};
    $('health').textContent = `${c.running ?? 0} running, ${c.queued ?? 0} queued`;
  } catch { /* the job list says more */ }
}

async function main() {
  await buildForm();
  $('submit-form').addEventListener('submit', submit);
  $('file').addEventListener('change', () => pickFile($('file').files[0] || null));
  const drop = $('drop');
  drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    if (e.dataTransfer.files.length) pickFile(e.dataTransfer.files[0]);
  });
  for (const input of document.querySelectorAll('#view-controls input')) input.addEventListener('change', showView);
  await refresh();
  setInterval(() => refresh().catch(() => {}), 500);
  setInterval(health, 3000);
  health();
}

main();
