//! An OpenAI-compatible chat-completions client: JSON answers, retries, a disk cache.
