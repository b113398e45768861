// The verdict of a browser check (check_report.mjs, tests/apps/check_tuner.mjs): each check
// prints PASS or FAIL with its detail, and Finish() ends the process with 0 when every check
// passed, else 1 and the list of the failed ones. Skip() ends it with 77, which CTest shows as
// skipped.

export const kSkipCode = 77;

const results = [];

export function Check(name, ok, detail = '') {
  results.push({ name, ok });
  console.log(`${ok ? 'PASS' : 'FAIL'}  ${name}${detail ? ` (${detail})` : ''}`);
  return ok;
}

// Whether some check has failed so far.
export function AnyFailed() {
  return results.some((r) => !r.ok);
}

export function Finish() {
  const failed = results.filter((r) => !r.ok);
  if (failed.length === 0) {
    console.log(`verdict: PASS, all ${results.length} checks`);
    process.exit(0);
  }
  console.log(`verdict: FAIL, ${failed.length} of ${results.length} checks failed:`);
  for (const r of failed) console.log(`  - ${r.name}`);
  process.exit(1);
}

export function Skip(reason) {
  console.log(`SKIPPED: ${reason}`);
  process.exit(kSkipCode);
}
