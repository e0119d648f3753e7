// The live WebSocket messages of the sessions API, as generated from shared/schemas into
// ../contracts.ts (ws_session_frame, ws_board, ws_event, ws_play_frame, ws_end, ws_play_input).
import type { WsBoard, WsEnd, WsError, WsEvent, WsPlayFrame, WsPlayInput, WsSessionFrame } from "../contracts";

export type SessionFrame = WsSessionFrame;
export type BoardMsg = WsBoard;
export type EventMsg = WsEvent;
/** The patient's frame; `browser_intent` (not sent by the server today) would let the pointer drive a robot. */
export type PlayFrame = WsPlayFrame & { browser_intent?: boolean };
export type EndMsg = WsEnd;
export type PlayInput = WsPlayInput;

export type LiveMessage = SessionFrame | BoardMsg | EventMsg | WsError;
export type PlayMessage = PlayFrame | BoardMsg | EndMsg | WsError;
