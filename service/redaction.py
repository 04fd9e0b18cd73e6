"""Secrets out of connection strings, for logs, error messages and ``/v1/info``.

libpq takes a password in three places: the URL's userinfo (``user:pw@host``), the URL's query
string (``?password=pw``, ``sslpassword=``), and keyword/value conninfo (``host=h password=pw``).
Milvus takes ``user:pw@`` and a ``token``. Every one of them is masked here, in any letter case.
"""

from __future__ import annotations

import re
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

# Query / conninfo keys whose value is a secret (libpq's password, sslpassword; Milvus's token).
SECRET_KEYS = frozenset({"password", "sslpassword", "token", "secret", "api_key", "apikey"})
MASK = "***"

# conninfo: key = value, value bare or single-quoted with backslash escapes
_CONNINFO = re.compile(r"(?P<key>\w+)\s*=\s*(?P<value>'(?:[^'\\]|\\.)*'|\S+)")


def redact_url(url: str) -> str:
    """``url`` (a URL or a libpq conninfo string) with every secret replaced by ``***``."""
    if "://" not in url:
        return _redact_conninfo(url)
    try:
        parts = urlsplit(url)
        _ = parts.port  # a malformed port raises here, not later
    except ValueError:
        return "<unparsable url>"
    netloc = parts.netloc
    if "@" in netloc:
        userinfo, host = netloc.rsplit("@", 1)
        user = userinfo.split(":", 1)[0]
        netloc = f"{user}:{MASK}@{host}" if ":" in userinfo else f"{user}@{host}"
    query = parts.query
    if query:
        pairs = parse_qsl(query, keep_blank_values=True)
        if any(k.lower() in SECRET_KEYS for k, _ in pairs):
            query = urlencode(
                [(k, MASK if k.lower() in SECRET_KEYS else v) for k, v in pairs], safe="*"
            )
    return urlunsplit(parts._replace(netloc=netloc, query=query))


def _redact_conninfo(text: str) -> str:
    def sub(m: re.Match[str]) -> str:
        return f"{m['key']}={MASK}" if m["key"].lower() in SECRET_KEYS else m[0]

    return _CONNINFO.sub(sub, text)
