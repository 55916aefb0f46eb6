// What every conformance input holds, as one JSON document on stdout (phri-data's own script,
// next to the vendored generator): the records `generate-inputs.ts` writes into each file, with
// bigints as decimal strings, byte arrays as lists of numbers and maps as objects.
import generateTestVariants from "../variants/generateTestVariants.ts";

function plain(value: unknown): unknown {
  if (typeof value === "bigint") {
    return value.toString();
  }
  if (value instanceof Uint8Array) {
    return Array.from(value);
  }
  if (value instanceof Map) {
    return Object.fromEntries(Array.from(value, ([k, v]) => [String(k), plain(v)]));
  }
  if (value instanceof Set) {
    return Array.from(value, plain);
  }
  if (value != undefined && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

const variants = Array.from(generateTestVariants(), (variant) => ({
  file: `${variant.baseName}/${variant.name}.mcap`,
  features: Array.from(variant.features).sort(),
  records: variant.records.map(plain),
}));
process.stdout.write(JSON.stringify(variants));
