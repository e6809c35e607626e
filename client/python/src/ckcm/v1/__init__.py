"""The generated stubs of the `ckcm.v1` API (proto/ckcm/v1/*.proto, one file a service).

`ckcm_pb2` holds every file's messages and enums (ckcm.proto imports them all publicly),
`ckcm_pb2_grpc` every service stub; `rigs_pb2`, `runs_pb2`, … are the files. Do not edit
them: `make stubs` (tools/generate_stubs.py) regenerates them, and a test checks that the
checked-in files equal a fresh generation.
"""
