# Added to compose.yaml by tests/container (podman-compose -f compose.yaml -f this): the workers
# honour the test-only fault injection, so that a chase named __slow__ sleeps 20 ms an iteration
# and a worker killed "mid-run" is killed mid-run however fast the machine.
services:
  worker:
    environment:
      PATHCHASE_FAULT_INJECTION: "1"
