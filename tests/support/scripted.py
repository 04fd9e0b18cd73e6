"""A real HTTP server on 127.0.0.1 with scripted replies, for client protocol tests (redirects,
retries, rollouts that vanish): what a client does with an answer, not what the service does."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

Reply = tuple[int, dict[str, str], bytes]


def json_reply(status: int, body: Any, **headers: str) -> Reply:
    return status, {"content-type": "application/json", **headers}, json.dumps(body).encode()


class Scripted:
    """Answers every request with ``reply``, or ``by_method[METHOD]`` when given; counts
    requests per method in ``count``."""

    def __init__(
        self,
        status: int = 200,
        headers: dict[str, str] | None = None,
        body: bytes = b"",
        *,
        by_method: dict[str, Reply] | None = None,
    ) -> None:
        self.count: dict[str, int] = {}
        default: Reply = (status, headers or {}, body)
        replies = by_method or {}
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def _reply(self) -> None:
                self.rfile.read(int(self.headers.get("content-length") or 0))
                outer.count[self.command] = outer.count.get(self.command, 0) + 1
                code, head, data = replies.get(self.command, default)
                self.send_response(code)
                for k, v in {**head, "content-length": str(len(data))}.items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(data)

            do_GET = do_POST = do_PUT = do_DELETE = _reply  # noqa: N815

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
