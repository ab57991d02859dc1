export interface BenchHeader {
  command: string;
  commit: string;
  date: string;
  machine: string;
  load: number | null;
}
export function benchHeader(command: string): BenchHeader;
export function headerMarkdown(header: BenchHeader): string;
