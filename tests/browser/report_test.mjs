// The report's browser test: Debian's chromium, headless, driven by
// playwright-core (tests/browser/package.json pins it; no browser download).
//
//   node tests/browser/report_test.mjs KNEEOPT_EXE SOURCE_DIR WORK_DIR
//
// Makes a small search, writes its report and an animation, and checks in
// the browser that the front has as many points as pareto.csv has rows,
// that clicking a point makes the curves that design's, that dragging the
// animation's slider moves the drawn patella, that a study's case selector
// offers every case, and that no page has a script or console error.
// Saves screenshots in WORK_DIR (and in $KNEEOPT_SCREENSHOTS when
// set).  Exits 77 (CTest's SKIP_RETURN_CODE) when chromium or the npm
// packages are absent: `./setup.sh --browser` installs them.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';

const [exe, src, work] = process.argv.slice(2).map((a) => a && path.resolve(a));
if (!exe || !src || !work) {
  console.error('usage: report_test.mjs KNEEOPT_EXE SOURCE_DIR WORK_DIR');
  process.exit(2);
}
const chromiumPath = process.env.KNEEOPT_CHROMIUM || '/usr/bin/chromium';
const require = createRequire(path.join(src, 'tests/browser/package.json'));
let chromium;
try {
  ({ chromium } = require('playwright-core'));
} catch (e) {
  console.log('SKIP: tests/browser/node_modules has no playwright-core (./setup.sh --browser)');
  process.exit(77);
}
if (!fs.existsSync(chromiumPath)) {
  console.log(`SKIP: no ${chromiumPath} (./setup.sh --browser installs Debian's chromium)`);
  process.exit(77);
}

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
const run = path.join(work, 'search');
const env = { ...process.env, OMP_NUM_THREADS: '2' };
execFileSync(exe, ['optimize', path.join(src, 'problems/hinge_design.yaml'), '-o', run,
  '--budget', '300', '--seed', '1', '--quiet'], { env, stdio: 'inherit' });
const report = path.join(work, 'report.html');
execFileSync(exe, ['report', run, '-o', report, '--quiet'], { env, stdio: 'inherit' });
const anim = path.join(work, 'animate.html');
execFileSync(exe, ['animate', path.join(src, 'problems/hinged_thesis.yaml'), '-o', anim,
  '--quiet'], { env, stdio: 'inherit' });
const natural = path.join(work, 'natural.html');
execFileSync(exe, ['animate', path.join(src, 'problems/natural_yz.yaml'), '-o', natural,
  '--quiet'], { env, stdio: 'inherit' });
const studyReport = path.join(work, 'study.html');
const studyDir = path.join(src, 'results/thesis_hinge_ap');
execFileSync(exe, ['report', studyDir, '-o', studyReport, '--quiet'], { env, stdio: 'inherit' });
const studyCases = fs.readFileSync(path.join(studyDir, 'summary.csv'), 'utf8').trim().split('\n').length - 1;
const rows = fs.readFileSync(path.join(run, 'pareto.csv'), 'utf8').trim().split('\n').length - 1;
// the same run without evaluations.csv (as a budget above 1,000,000 or
// --no-csv leaves it): its report reads evaluations.bin
const runBin = path.join(work, 'search_bin');
fs.cpSync(run, runBin, { recursive: true });
fs.rmSync(path.join(runBin, 'evaluations.csv'));
const reportBin = path.join(work, 'report_bin.html');
execFileSync(exe, ['report', runBin, '-o', reportBin, '--quiet'], { env, stdio: 'inherit' });

const shots = [work];
if (process.env.KNEEOPT_SCREENSHOTS) shots.push(process.env.KNEEOPT_SCREENSHOTS);
async function shot(target, name, opts = {}) {
  for (const dir of shots) {
    fs.mkdirSync(dir, { recursive: true });
    await target.screenshot({ path: path.join(dir, name), ...opts });
  }
}

const browser = await chromium.launch({ executablePath: chromiumPath, headless: true,
  args: ['--no-sandbox', '--disable-gpu'] });
try {
  const errors = [];
  // an offline page: any request beyond the file itself is a defect
  const requests = [];
  // every page: script errors and console errors are failures
  async function open(file, viewport) {
    const p = await browser.newPage({ viewport });
    p.on('pageerror', (e) => errors.push(`${path.basename(file)}: ${e}`));
    p.on('console', (m) => {
      if (m.type() === 'error') errors.push(`${path.basename(file)}: console: ${m.text()}`);
    });
    p.on('request', (r) => { if (!r.url().startsWith('file:')) requests.push(r.url()); });
    await p.goto('file://' + file);
    await p.waitForSelector('body[data-ready="1"]', { timeout: 20000 });
    return p;
  }
  const page = await open(report, { width: 1440, height: 1000 });

  const npts = await page.locator('circle.front-pt').count();
  check(rows > 1, `the small search has a front of ${rows} designs (more than 1, for the click)`);
  check(npts === rows, `the front shows ${npts} points, pareto.csv has ${rows} rows`);
  check(await page.locator('#nominal-pt').count() === 1, 'the nominal design is marked');
  // hovering shows a design's variables and objectives (a Pareto point,
  // and one of the other evaluations)
  await page.locator('circle.front-pt').first().hover();
  let tip = await page.locator('#tip').textContent();
  check(/Pareto/.test(tip) && /hinge\.x = /.test(tip) && /Fr_max = /.test(tip),
    `hovering a Pareto point shows its variables and objectives (${tip.split('\n')[0]})`);
  check(await page.locator('circle.cloud-pt').count() > 0, 'the other feasible evaluations are drawn');
  await page.locator('circle.cloud-pt').first().dispatchEvent('mousemove');
  tip = await page.locator('#tip').textContent();
  check(/feasible/.test(tip) && /ma_eff_mean = /.test(tip), 'hovering another evaluation shows it too');

  // click a point that is not the selected one: the curves become its
  const before = await page.locator('#curve-0-sel').getAttribute('d');
  const beforeDesign = await page.locator('#curve-0-sel').getAttribute('data-design');
  const target = page.locator(`circle.front-pt:not(.sel)`).last();
  const want = await target.getAttribute('data-index');
  await target.click();
  const afterDesign = await page.locator('#curve-0-sel').getAttribute('data-design');
  const after = await page.locator('#curve-0-sel').getAttribute('data-design') &&
    await page.locator('#curve-0-sel').getAttribute('d');
  check(want !== beforeDesign, `the clicked design ${want} is another than the selected ${beforeDesign}`);
  check(afterDesign === want, `after the click the curves are design ${afterDesign}'s (clicked ${want})`);
  check(after !== before, 'the ma_eff curve changed');
  for (let i = 1; i < 4; i++)
    check(await page.locator(`#curve-${i}-sel`).getAttribute('data-design') === want,
      `curve ${i} is design ${want}'s`);
  check(await page.locator('#sel-label').getAttribute('data-index') === want,
    'the selected design\'s label names it');
  check(await page.locator('#curve-0-ref').count() === 1, 'the nominal\'s curve is drawn beside it');
  await shot(page, 'report.png', { fullPage: true });

  // the report read from evaluations.bin draws the same cloud, names its
  // source, and its points show their variables (made again from their
  // Sobol index) and, for an infeasible one, its reason and detail
  {
    const pb = await open(reportBin, { width: 1440, height: 1000 });
    for (const cls of ['circle.cloud-pt', 'path.inf-pt']) {
      const a = await page.locator(cls).count(), b = await pb.locator(cls).count();
      check(a > 0 && a === b, `${cls}: ${b} points from evaluations.bin, ${a} from evaluations.csv`);
    }
    check(await pb.getByText(/drawn, from evaluations\.bin\)/).count() === 1,
      'the legend names evaluations.bin');
    await pb.locator('circle.cloud-pt').first().dispatchEvent('mousemove');
    let t = await pb.locator('#tip').textContent();
    check(/hinge\.x = /.test(t) && /ma_eff_mean = /.test(t), 'a point of the store shows its variables and objectives');
    await pb.locator('path.inf-pt').first().dispatchEvent('mousemove');
    t = await pb.locator('#tip').textContent();
    check(/^infeasible: \w+ \(.+\)/.test(t) && /hinge\.x = /.test(t),
      `an infeasible point shows its reason and detail (${t.split('\n')[0].slice(0, 80)})`);
    await pb.close();
  }

  // drag the animation's slider: the drawn patella moves
  async function dragCheck(p, label) {
    const pat = p.locator('#anim-patella');
    const p0 = await pat.getAttribute('points');
    const o0 = await pat.getAttribute('data-origin');
    const slider = p.locator('#anim-slider');
    await slider.scrollIntoViewIfNeeded();
    const box = await slider.boundingBox();
    await p.mouse.move(box.x + 3, box.y + box.height / 2);
    await p.mouse.down();
    await p.mouse.move(box.x + box.width * 0.5, box.y + box.height / 2, { steps: 8 });
    await p.mouse.move(box.x + box.width * 0.7, box.y + box.height / 2, { steps: 8 });
    await p.mouse.up();
    const v = Number(await slider.inputValue());
    const p1 = await pat.getAttribute('points');
    const o1 = await pat.getAttribute('data-origin');
    check(v > 0, `${label}: the slider moved to frame ${v}`);
    check(p1 && p0 && p1 !== p0, `${label}: the drawn patella moved`);
    check(o1 !== o0, `${label}: the patella's origin moved (${o0} -> ${o1})`);
    const read = await p.locator('.readout').last().textContent();
    check(/theta \d/.test(read), `${label}: the frame's numbers are shown (${read.split('\n')[0]})`);
  }
  await dragCheck(page, 'report');
  await shot(page.locator('#anim'), 'report-animation.png');
  check(errors.length === 0, `no script errors in the report (${errors.join('; ')})`);

  const page2 = await open(anim, { width: 1200, height: 1100 });
  await dragCheck(page2, 'animate');
  // play runs the frames on
  const s0 = Number(await page2.locator('#anim-slider').inputValue());
  await page2.locator('#anim-play').click();
  await page2.waitForTimeout(500);
  await page2.locator('#anim-play').click();
  const s1 = Number(await page2.locator('#anim-slider').inputValue());
  check(s1 !== s0, `play advances the frames (${s0} -> ${s1})`);
  await shot(page2, 'animate.png');
  const page3 = await open(natural, { width: 1200, height: 1100 });
  await dragCheck(page3, 'animate (natural knee)');
  await shot(page3, 'animate-natural.png');
  // a study's report: the case selector changes the case shown
  const page4 = await open(studyReport, { width: 1440, height: 1000 });
  const caseSel = page4.locator('select').first();
  const ncases = await caseSel.locator('option').count();
  check(ncases === studyCases, `the study's selector offers ${ncases} cases, summary.csv has ${studyCases} rows`);
  const text0 = await page4.locator('#app').textContent();
  await caseSel.selectOption({ index: ncases - 1 });
  check(await page4.locator('#app').textContent() !== text0, 'choosing another case changes the page');
  await shot(page4, 'study.png', { fullPage: true });
  check(errors.length === 0, `no script errors (${errors.join('; ')})`);
  check(requests.length === 0, `nothing fetched (${requests.join(', ')})`);
} finally {
  await browser.close();
}
console.log(failures ? `${failures} checks failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
