"""The generated stubs of the `ckcm.v1` API (proto/ckcm/v1/ckcm.proto).

`ckcm_pb2` holds the messages and enums, `ckcm_pb2_grpc` the service stubs. Do not edit
them: `make stubs` (tools/generate_stubs.py) regenerates them, and a test checks that the
checked-in files equal a fresh generation.
"""
