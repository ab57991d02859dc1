/** Set by vite.config.ts: "ort/" in builds (ORT runtime files shipped there), "" in the dev server. */
declare const __MLCT_ORT_DIR__: string;
