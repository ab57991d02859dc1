/** Fetches and validates models/manifest.json; every failure says what to do about it. */
import { validateManifest, type Manifest } from './manifest';

export async function loadManifest(url: URL): Promise<Manifest> {
  let response: Response;
  try {
    response = await fetch(url, { cache: 'no-cache' });
  } catch (error) {
    throw new Error(`manifest.json could not be fetched from ${url.href} (${String(error)})`);
  }
  if (!response.ok) {
    throw new Error(`manifest.json: HTTP ${response.status} from ${url.href}. The models are missing: run the export to write public/models/.`);
  }
  let json: unknown;
  try {
    json = await response.json();
  } catch {
    throw new Error('manifest.json is not valid JSON (truncated or hand-edited?): re-run the export.');
  }
  return validateManifest(json);
}
