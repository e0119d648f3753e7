// The stored samples of a session, page by page (GET /sessions/{id}/samples?format=json; the API
// serves at most 10,000 rows a page). Callers stop early by breaking out of the loop.
import { api } from "./api";
import type { SamplesPage } from "./rest";

export const PAGE_ROWS = 10_000;

export async function* samplePages(sessionId: number, maxPages = 200): AsyncGenerator<SamplesPage> {
  let offset: number | null = 0;
  for (let n = 0; offset !== null && n < maxPages; n++) {
    const page: SamplesPage = await api.get<SamplesPage>(
      `/sessions/${sessionId}/samples?format=json&offset=${offset}&limit=${PAGE_ROWS}`);
    yield page;
    offset = page.rows.length ? page.next_offset : null;
  }
}
