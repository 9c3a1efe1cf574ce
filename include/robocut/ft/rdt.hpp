// ATI Net F/T and Axia "RDT" over UDP: request and record codecs as pure functions over bytes.
// All fields big-endian. No allocation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace robocut::ft::rdt {

inline constexpr std::uint16_t kHeader = 0x1234;
inline constexpr std::size_t kRequestSize = 8;
inline constexpr std::size_t kExtendedRequestSize =
    14;  ///< Net F/T only: stream to another address
inline constexpr std::size_t kRecordSize = 36;
inline constexpr std::uint16_t kDefaultPort = 49152;

/// Command codes (hexadecimal: some public drivers wrongly use decimal 41/42).
enum Command : std::uint16_t {
  kStop = 0x0000,
  kStartSingle = 0x0001,     ///< Axia: one record per datagram
  kStartRealtime = 0x0002,   ///< Net F/T: high-speed real-time streaming
  kStartBuffered = 0x0003,   ///< Net F/T buffered / Axia multi-block: rdtSize records per datagram
  kStartMultiUnit = 0x0004,  ///< Net F/T synchronised multi-unit streaming
  kResetThresholdLatch = 0x0041,
  kSetSoftwareBias = 0x0042,  ///< tare in the device
};

struct Request {
  std::uint16_t command = kStop;
  std::uint32_t sample_count = 0;  ///< 0 = stream until stopped; N = N records
};

/// One 36-byte record.
struct Record {
  std::uint32_t rdt_sequence = 0;  ///< 1 at the first record of each request, wraps
  std::uint32_t ft_sequence = 0;   ///< internal sample counter, free running, wraps
  std::uint32_t status = 0;        ///< status word (status.hpp)
  std::int32_t counts[6] = {};     ///< Fx Fy Fz Tx Ty Tz in counts
};

void encode_request(const Request& r, std::uint8_t out[kRequestSize]) noexcept;
enum class RequestError { kNone, kWrongLength, kWrongHeader };
/// Decode an 8-byte request (or the 14-byte extended form, whose address is ignored here).
RequestError decode_request(const std::uint8_t* p, std::size_t n, Request& out) noexcept;

void encode_record(const Record& r, std::uint8_t out[kRecordSize]) noexcept;
void decode_record(const std::uint8_t in[kRecordSize], Record& out) noexcept;

enum class DatagramError { kNone, kEmpty, kPartialRecord, kTooManyRecords };
/// Decode a datagram of n / 36 records (real-time mode: 1; buffered: rdtSize). Writes at most
/// `max` records; returns how many, with `err` set when the datagram is malformed (nothing is
/// decoded then: a datagram with a partial record is dropped whole).
int decode_datagram(const std::uint8_t* p, std::size_t n, Record* out, int max,
                    DatagramError& err) noexcept;

const char* to_string(DatagramError e) noexcept;

}  // namespace robocut::ft::rdt
