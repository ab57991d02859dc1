/**
 * GLTFExporter reads its merged Blob back with FileReader, which Node lacks (Blob it has).
 * This is the minimal stand-in for readAsArrayBuffer + onloadend; the browser has the real one.
 */
export function installFileReader(): void {
  if ('FileReader' in globalThis) return;
  class NodeFileReader {
    result: ArrayBuffer | null = null;
    onloadend: (() => void) | null = null;
    readAsArrayBuffer(blob: Blob): void {
      void blob.arrayBuffer().then((buffer) => {
        this.result = buffer;
        this.onloadend?.();
      });
    }
  }
  Object.assign(globalThis, { FileReader: NodeFileReader });
}
