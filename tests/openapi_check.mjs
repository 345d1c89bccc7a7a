// openapi_check.mjs DESCRIPTION.json [CALLS_DIR] - the API description
// checked by a real OpenAPI 3.1 validator (@seriousme/openapi-schema-
// validator), then every recorded call (tests/api_curl: the examples of
// README.md and docs/ sent to the daemon) against it: the operation is
// described, its status is one of the operation's responses, a success's
// media type is one the response lists, a JSON answer is valid against
// that response's schema and a JSON request body against the operation's
// request schema (ajv, draft 2020-12, the description's own schemas).
// Prints "ok NAME" or "FAIL NAME: why" a line; tests/test_openapi.sh counts
// them.  NODE_PATH names the test tools' node_modules.
import fs from 'fs';
import path from 'path';
import { pathToFileURL } from 'url';

const mods = process.env.NODE_PATH.split(':')[0];
const imp = (p) => import(pathToFileURL(path.join(mods, p)).href);
const { Validator } = await imp('@seriousme/openapi-schema-validator/index.js');
const Ajv2020 = (await imp('ajv/dist/2020.js')).default;

const [descPath, callsDir] = process.argv.slice(2);
const doc = JSON.parse(fs.readFileSync(descPath, 'utf8'));
const say = (ok, name, why) => console.log(ok ? `ok ${name}` : `FAIL ${name}: ${why}`);

const res = await new Validator().validate(doc);
say(res.valid, 'description_is_valid_openapi_3_1', JSON.stringify(res.errors ?? null).slice(0, 2000));
if (!callsDir) process.exit(0);

const ajv = new Ajv2020({ strict: false, allErrors: true });
ajv.addSchema({ $id: 'https://shigusa.invalid/api', components: doc.components });
// a schema of the paths, its references made absolute (into the components)
const schemaOf = (s) =>
  JSON.parse(JSON.stringify(s).replace(/"\$ref":"#\//g, '"$ref":"https://shigusa.invalid/api#/'));
const check = (schema, value) => {
  const v = ajv.compile(schemaOf(schema));
  return v(value) ? '' : ajv.errorsText(v.errors).slice(0, 600);
};

// "/v1/recordings/rec-1" -> the path template "/v1/recordings/{id}"
const templates = Object.keys(doc.paths).map((t) => ({
  t,
  re: new RegExp('^' + t.replace(/\{[^}]+\}/g, '[^/]+') + '$'),
}));
const findPath = (p) => templates.find((x) => x.re.test(p));

const n = Number(fs.readFileSync(path.join(callsDir, 'count'), 'utf8'));
for (let i = 1; i <= n; i++) {
  const f = (ext) => path.join(callsDir, `${i}.${ext}`);
  const src = fs.readFileSync(f('src'), 'utf8').trim();
  const [method, url, status] = fs.readFileSync(f('meta'), 'utf8').trim().split(' ');
  const u = new URL(url);
  const name = `${src} ${method} ${u.pathname}${u.search ? '?…' : ''} ${status}`;
  const tp = findPath(u.pathname);
  const op = tp && doc.paths[tp.t][method.toLowerCase()];
  if (!op) {
    say(false, name, 'no such operation in the description');
    continue;
  }
  const resp = op.responses[status];
  if (!resp) {
    say(false, name, `status ${status} is not a response of ${op.operationId}`);
    continue;
  }
  const hdr = fs.readFileSync(f('hdr'), 'utf8');
  const ct = ((hdr.match(/^content-type:\s*([^;\r\n]+)/im) || [])[1] || '').trim();
  const body = fs.readFileSync(f('body'));
  let why = '';
  if (!/^2/.test(status)) why = `the example answers ${status}, not a success`;
  else if (resp.content && !resp.content[ct])
    why = `media type '${ct}' is not one of ${Object.keys(resp.content).join(', ')}`;
  else if (ct === 'application/x-ndjson') {
    // a stream: every line one JSON value
    const bad = body.toString('utf8').split('\n').filter((l) => l.trim()).findIndex((l) => {
      try {
        JSON.parse(l);
        return false;
      } catch {
        return true;
      }
    });
    if (bad >= 0) why = `line ${bad + 1} of the stream is not JSON`;
  } else if (resp.content && /^application\/(.*\+)?json$/.test(ct) && body.length) {
    let j;
    try {
      j = JSON.parse(body.toString('utf8'));
    } catch (e) {
      why = `the answer is not JSON: ${e.message}`;
    }
    if (j !== undefined) why = check(resp.content[ct].schema, j);
  }
  if (!why && fs.existsSync(f('req')) && op.requestBody) {
    const rb = op.requestBody.content['application/json'];
    let j;
    try {
      j = JSON.parse(fs.readFileSync(f('req'), 'utf8'));
    } catch (e) {
      why = `the request body is not JSON: ${e.message}`;
    }
    if (rb && j !== undefined) {
      const e = check(rb.schema, j);
      if (e) why = `request body: ${e}`;
    }
  }
  say(!why, name, why);
}
