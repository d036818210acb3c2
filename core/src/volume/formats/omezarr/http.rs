//! A read-only Zarr store over HTTP(S): each key is `GET <base>/<key>`; 404 is a missing key
//! (a chunk that is missing reads as the fill value, as on disk).
//!
//! Written on `ureq` (rustls with the `ring` provider, Mozilla's roots: no OpenSSL). Whole
//! objects are fetched (a plain static server such as `python3 -m http.server` has no range
//! requests); byte ranges are cut from them.

use std::sync::Arc;
use std::time::Duration;

use zarrs::storage::byte_range::ByteRangeIterator;
use zarrs::storage::{Bytes, MaybeBytes, MaybeBytesIterator, ReadableStorageTraits, StorageError, StoreKey};

/// The largest object one GET may return (a chunk or a metadata file).
const MAX_OBJECT_BYTES: u64 = 4 << 30;

/// How long one request may take before it is given up.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(60);

/// A store whose keys are URLs under `base_url`.
pub struct HttpStore {
    base_url: String,
    agent: ureq::Agent,
}

impl HttpStore {
    /// A store for `base_url` (`http://host/path/store.zarr`, a trailing `/` allowed).
    pub fn new(base_url: &str) -> HttpStore {
        // ring, not aws-lc-rs: it builds with `cc` alone and quickly. rustls 0.23.48 deprecates its
        // provider for lacking post-quantum key exchange, which reading image stores can do without.
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let tls = ureq::tls::TlsConfig::builder().unversioned_rustls_crypto_provider(provider).build();
        let config =
            ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(REQUEST_TIMEOUT)).tls_config(tls).build();
        HttpStore { base_url: base_url.trim_end_matches('/').to_owned(), agent: config.into() }
    }

    /// The URL of `key`.
    pub fn url_of(&self, key: &StoreKey) -> String {
        format!("{}/{}", self.base_url, key.as_str().trim_start_matches('/'))
    }
}

impl ReadableStorageTraits for HttpStore {
    fn get(&self, key: &StoreKey) -> Result<MaybeBytes, StorageError> {
        // The messages leave the URL out: the reader's errors start with the key's URL.
        let failed = |what: String| StorageError::Other(what);
        let mut response = self.agent.get(&self.url_of(key)).call().map_err(|e| failed(e.to_string()))?;
        match response.status().as_u16() {
            200 => {
                let body = response.body_mut().with_config().limit(MAX_OBJECT_BYTES).read_to_vec();
                Ok(Some(Bytes::from(body.map_err(|e| failed(e.to_string()))?)))
            }
            404 => Ok(None),
            status => Err(failed(format!("HTTP status {status}"))),
        }
    }

    fn get_partial_many<'a>(&'a self, key: &StoreKey, byte_ranges: ByteRangeIterator<'a>) -> Result<MaybeBytesIterator<'a>, StorageError> {
        let Some(whole) = self.get(key)? else {
            return Ok(None);
        };
        let size = whole.len() as u64;
        let parts = byte_ranges.map(move |range| {
            let (start, end) = (range.start(size), range.end(size));
            if start > end || end > size {
                return Err(StorageError::Other(format!("byte range {start}..{end} past its {size} bytes")));
            }
            Ok(whole.slice(start as usize..end as usize))
        });
        Ok(Some(Box::new(parts)))
    }

    fn size_key(&self, key: &StoreKey) -> Result<Option<u64>, StorageError> {
        Ok(self.get(key)?.map(|bytes| bytes.len() as u64))
    }

    fn supports_get_partial(&self) -> bool {
        false
    }
}
