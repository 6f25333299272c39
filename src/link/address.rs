//! Connection addresses in rust-mavlink's syntax (`udpin:host:port`,
//! `udpout:`, `tcpin:`, `tcpout:`, `serial:/dev/ttyUSB0:57600`), parsed into a
//! typed value before any socket is opened so a typo is reported as bad input
//! (exit 2) and not as a missing vehicle (exit 3). `Display` writes back the
//! string rust-mavlink's `connect_async` accepts.

use std::fmt;
use std::str::FromStr;

/// A parsed link address.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Address {
    /// Listen for UDP datagrams on `host:port`; replies go to whoever spoke last.
    UdpIn(String),
    /// Send UDP datagrams to `host:port` from an ephemeral port.
    UdpOut(String),
    /// Accept a TCP connection on `host:port`.
    TcpIn(String),
    /// Connect to a TCP server at `host:port`.
    TcpOut(String),
    /// A serial device at a baud rate.
    Serial {
        /// Device path, e.g. `/dev/ttyUSB0`.
        path: String,
        /// Baud rate, e.g. 57600.
        baud: u32,
    },
}

/// Why an address string was refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum AddressError {
    /// The scheme before the first `:` is not one we know.
    #[error(
        "address `{0}`: unknown scheme (expected udpin:, udpout:, tcpin:, tcpout: or serial:)"
    )]
    Scheme(String),
    /// A network address lacks `host:port` or the port is not a number.
    #[error("address `{0}`: expected host:port with a numeric port")]
    HostPort(String),
    /// A serial address lacks the device or the baud rate.
    #[error("address `{0}`: expected serial:DEVICE:BAUD with a numeric baud rate")]
    Serial(String),
}

fn host_port(full: &str, rest: &str) -> Result<String, AddressError> {
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| AddressError::HostPort(full.to_string()))?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(AddressError::HostPort(full.to_string()));
    }
    Ok(rest.to_string())
}

impl FromStr for Address {
    type Err = AddressError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (scheme, rest) = s
            .split_once(':')
            .ok_or_else(|| AddressError::Scheme(s.to_string()))?;
        match scheme {
            "udpin" => Ok(Address::UdpIn(host_port(s, rest)?)),
            "udpout" => Ok(Address::UdpOut(host_port(s, rest)?)),
            "tcpin" => Ok(Address::TcpIn(host_port(s, rest)?)),
            "tcpout" => Ok(Address::TcpOut(host_port(s, rest)?)),
            "serial" => {
                let (path, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| AddressError::Serial(s.to_string()))?;
                let baud = baud
                    .parse::<u32>()
                    .map_err(|_| AddressError::Serial(s.to_string()))?;
                if path.is_empty() || baud == 0 {
                    return Err(AddressError::Serial(s.to_string()));
                }
                Ok(Address::Serial {
                    path: path.to_string(),
                    baud,
                })
            }
            _ => Err(AddressError::Scheme(s.to_string())),
        }
    }
}

impl fmt::Display for Address {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Address::UdpIn(a) => write!(f, "udpin:{a}"),
            Address::UdpOut(a) => write!(f, "udpout:{a}"),
            Address::TcpIn(a) => write!(f, "tcpin:{a}"),
            Address::TcpOut(a) => write!(f, "tcpout:{a}"),
            Address::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_scheme() {
        for s in [
            "udpin:0.0.0.0:14550",
            "udpout:127.0.0.1:14540",
            "tcpin:127.0.0.1:5760",
            "tcpout:localhost:5760",
            "serial:/dev/ttyUSB0:57600",
        ] {
            let a: Address = s.parse().unwrap();
            assert_eq!(a.to_string(), s);
        }
    }

    #[test]
    fn refuses_typos() {
        assert!(matches!(
            "udp:1.2.3.4:5".parse::<Address>(),
            Err(AddressError::Scheme(_))
        ));
        assert!(matches!(
            "udpin:1.2.3.4".parse::<Address>(),
            Err(AddressError::HostPort(_))
        ));
        assert!(matches!(
            "tcpout:host:99999".parse::<Address>(),
            Err(AddressError::HostPort(_))
        ));
        assert!(matches!(
            "serial:/dev/ttyS0".parse::<Address>(),
            Err(AddressError::Serial(_))
        ));
        assert!(matches!(
            "serial:/dev/ttyS0:fast".parse::<Address>(),
            Err(AddressError::Serial(_))
        ));
    }
}
