// Where the report was made: the git commit of the scripts' checkout and the machine.
import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import os from 'node:os';
import { fileURLToPath } from 'node:url';

// The checkout these scripts belong to, wherever they are started from.
export const REPO_ROOT = fileURLToPath(new URL('../..', import.meta.url));

export function git(args) {
  try {
    return execFileSync('git', args, { cwd: REPO_ROOT, encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] }).trim();
  } catch {
    return null;
  }
}

// {commit, subject, dirty}: dirty lists whether tracked files differ from the commit.
export function gitInfo() {
  const commit = git(['rev-parse', 'HEAD']);
  const subject = git(['log', '-1', '--format=%s']);
  const dirty = git(['status', '--porcelain', '--untracked-files=no']);
  return { commit: commit || 'unknown', subject: subject || '', dirty: Boolean(dirty) };
}

// {sha, subject} of a commit of this checkout (any name git knows); throws when there is none.
export function commitInfo(name) {
  const sha = git(['rev-parse', '--verify', '--quiet', `${name}^{commit}`]);
  if (!sha) throw new Error(`report: '${name}' is not a commit of this checkout`);
  return { sha, subject: git(['log', '-1', '--format=%s', sha]) || '' };
}

// {cpu, cores, memoryGiB, kernel} from /proc/cpuinfo and /proc/meminfo.
export function machineInfo() {
  let cpu = 'unknown';
  let cores = os.availableParallelism();
  try {
    const info = readFileSync('/proc/cpuinfo', 'utf8');
    cpu = info.match(/^model name\s*:\s*(.+)$/m)?.[1] ?? cpu;
    cores = (info.match(/^processor\s*:/gm) || []).length || cores;
  } catch {
    // not Linux: keep os's answers
  }
  let memoryGiB = os.totalmem() / 2 ** 30;
  try {
    const kb = Number(readFileSync('/proc/meminfo', 'utf8').match(/^MemTotal:\s*(\d+)/m)?.[1]);
    if (kb) memoryGiB = kb / 2 ** 20;
  } catch {
    // keep os.totalmem()
  }
  return { cpu, cores, memoryGiB, kernel: `${os.type()} ${os.release()} ${os.arch()}` };
}
