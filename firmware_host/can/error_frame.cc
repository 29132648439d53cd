// Decodes SocketCAN error frames into bus events (classes and bits from <linux/can/error.h>).
#include <linux/can.h>
#include <linux/can/error.h>

#include "can/can_frame.h"

namespace dodont::can {

static_assert(CAN_ERR_FLAG == kErrFlag, "error flag must match <linux/can.h>");

ErrorFrameInfo decode_error_frame(const CanFrame& frame) {
  ErrorFrameInfo info;
  if (!frame.error()) return info;
  const uint32_t cls = frame.id & CAN_ERR_MASK;
  // A short error frame is treated as zero payload: class bits alone still count.
  const auto byte = [&](int i) -> uint8_t { return i < frame.len ? frame.data[i] : 0; };
  if (cls & CAN_ERR_BUSOFF) info.events |= kEventBusOff;
  if (cls & CAN_ERR_RESTARTED) info.events |= kEventRestarted;
  if (cls & CAN_ERR_TX_TIMEOUT) info.events |= kEventTxTimeout;
  if (cls & CAN_ERR_ACK) info.events |= kEventNoAck;
  if (cls & CAN_ERR_LOSTARB) info.events |= kEventLostArbitration;
  if (cls & (CAN_ERR_PROT | CAN_ERR_BUSERROR)) info.events |= kEventProtocol;
  if (cls & CAN_ERR_CRTL) {
    const uint8_t ctrl = byte(1);
    if (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))
      info.events |= kEventErrorPassive;
    if (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING))
      info.events |= kEventErrorWarning;
    if (ctrl & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) info.events |= kEventOverflow;
    if (ctrl & CAN_ERR_CRTL_ACTIVE) info.events |= kEventErrorActive;
  }
  if (cls & CAN_ERR_CNT) {
    info.has_counters = true;
    info.tx_errors = byte(6);
    info.rx_errors = byte(7);
  }
  return info;
}

const char* bus_event_name(uint32_t event_bit) {
  switch (event_bit) {
    case kEventBusOff:
      return "bus-off";
    case kEventErrorPassive:
      return "error-passive";
    case kEventErrorWarning:
      return "error-warning";
    case kEventRestarted:
      return "restarted";
    case kEventErrorActive:
      return "error-active";
    case kEventTxTimeout:
      return "tx-timeout";
    case kEventNoAck:
      return "no-ack";
    case kEventOverflow:
      return "overflow";
    case kEventProtocol:
      return "protocol-error";
    case kEventLostArbitration:
      return "lost-arbitration";
    default:
      return "none";
  }
}

}  // namespace dodont::can
