//! The `ckcm.v1` gRPC API: messages, service clients and servers generated from
//! `proto/ckcm/v1/*.proto` (one file a service, one package; `ckcm.proto` imports them
//! all), and its encoded file descriptor set (every file) for reflection and recordings.

#![allow(missing_docs)]

pub mod codec;

/// Package `ckcm.v1`.
pub mod v1 {
    #![allow(clippy::all, clippy::pedantic)]
    tonic::include_proto!("ckcm.v1");
}

/// The encoded `FileDescriptorSet` of `ckcm.v1`, for `tonic-reflection`.
pub const FILE_DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/ckcm_v1_descriptor.bin"));
