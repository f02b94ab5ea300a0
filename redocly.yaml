# `npx @redocly/cli lint openapi.yaml`: the recommended rules, less one that does not fit
# /healthz, /metrics and /openapi.yaml, which have no client error to report.
extends:
  - recommended
rules:
  operation-4xx-response: off
