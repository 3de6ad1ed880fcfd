// What the browser tests share: their command line and headless Chromium.
import { chromium } from 'playwright-core';

// The value after `name` on the command line, else `fallback`.
export function arg(name, fallback) {
  const i = process.argv.indexOf(name);
  return i >= 0 && i + 1 < process.argv.length ? process.argv[i + 1] : fallback;
}

// Debian's chromium, drawing WebGL in software (SwiftShader): no GPU on CI machines.
export function launchChromium(executablePath) {
  return chromium.launch({
    executablePath,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
}
