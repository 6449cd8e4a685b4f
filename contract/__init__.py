"""The wire contract between the server and its clients: request and response schemas
(``schemas``), the encoding of arrays (``wire``) and the checkpoint bundle format
(``bundle``).  It imports pydantic, numpy and ``biadapt`` only (never torch, FastAPI or
httpx), so ``service/`` and ``client/`` both depend on it and neither on the other."""
