"""ROS 2 message types as Cyclone DDS IDL structs, for talking to hypoid_dynamics
without a ROS install.

Wire compatibility rests on three things, all of which must match what ros2-client
(and any ROS 2 RMW) puts on the wire:
  * the DDS type name, `pkg::msg::dds_::Type_` (or `pkg::srv::dds_::Type_Request_`),
    which is what endpoint matching compares when the remote side (rustdds) sends no
    XTypes type information;
  * the field order of the .msg files (XCDR1 is positional: names are irrelevant);
  * the field widths (`byte` and `uint8` are both one octet; `float64[]` is an
    unbounded sequence).
Every nested struct needs its own ROS typename too, because Cyclone sends it in its
type information and a Cyclone-to-Cyclone match (the self-test) compares them.

The structs default to "final" extensibility, so Cyclone encodes them as plain XCDR1
(encapsulation 00 01 = CDR little endian), which is what ros2-client reads and writes.
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, byte, float64, int32, int64, sequence, uint8, uint32, uint64

# --------------------------------------------------------------------------- builtins


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


def time_to_float(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


def float_to_time(s: float) -> Time:
    sec = int(s // 1)
    nanosec = int(round((s - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


# --------------------------------------------------------------------------- std_msgs


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64 = 0.0


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


# --------------------------------------------------------------------------- rosgraph_msgs


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


# --------------------------------------------------------------------------- rcl_interfaces


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    """rcl_interfaces/msg/Log, what rclcpp publishes on /rosout (levels: DEBUG 10, INFO 20,
    WARN 30, ERROR 40, FATAL 50)."""

    stamp: Time = field(default_factory=Time)
    level: uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: uint32 = 0


# --------------------------------------------------------------------------- geometry_msgs


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


# --------------------------------------------------------------------------- tf2 (/tf_static)


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


# --------------------------------------------------------------------------- diagnostic_msgs


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: byte = 0  # .msg `byte`: one octet, OK=0 WARN=1 ERROR=2 STALE=3
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


# --------------------------------------------------------------------------- hypoid_msgs (msg/msg/*.msg)


@dataclass
class MeshForce(IdlStruct, typename="hypoid_msgs::msg::dds_::MeshForce_"):
    header: Header = field(default_factory=Header)
    force: float64 = 0.0
    static_force: float64 = 0.0
    stiffness: float64 = 0.0
    contact: uint8 = 0
    mesh_frequency: float64 = 0.0
    pinion_speed: float64 = 0.0
    pinion_torque: float64 = 0.0


@dataclass
class TransmissionError(IdlStruct, typename="hypoid_msgs::msg::dds_::TransmissionError_"):
    header: Header = field(default_factory=Header)
    dynamic: float64 = 0.0
    loaded_static: float64 = 0.0
    relative: float64 = 0.0


@dataclass
class DynamicsWaveform(IdlStruct, typename="hypoid_msgs::msg::dds_::DynamicsWaveform_"):
    header: Header = field(default_factory=Header)
    sample_rate: float64 = 0.0
    first_index: uint64 = 0
    mesh_force: sequence[float64] = field(default_factory=list)
    dynamic_te: sequence[float64] = field(default_factory=list)
    pinion_bearing_force_x: sequence[float64] = field(default_factory=list)
    pinion_bearing_force_y: sequence[float64] = field(default_factory=list)
    pinion_bearing_force_z: sequence[float64] = field(default_factory=list)
    gear_bearing_force_x: sequence[float64] = field(default_factory=list)
    gear_bearing_force_y: sequence[float64] = field(default_factory=list)
    gear_bearing_force_z: sequence[float64] = field(default_factory=list)
    contact: sequence[uint8] = field(default_factory=list)


@dataclass
class SensorWaveform(IdlStruct, typename="hypoid_msgs::msg::dds_::SensorWaveform_"):
    header: Header = field(default_factory=Header)
    name: str = ""
    unit: str = ""
    sample_rate: float64 = 0.0
    first_index: uint64 = 0
    samples: sequence[float64] = field(default_factory=list)


@dataclass
class SensorLevels(IdlStruct, typename="hypoid_msgs::msg::dds_::SensorLevels_"):
    header: Header = field(default_factory=Header)
    name: str = ""
    unit: str = ""
    rms: float64 = 0.0
    a_weighted_rms: float64 = 0.0
    level_db: float64 = 0.0
    window_duration: float64 = 0.0
    window_samples: uint64 = 0
    clipped_samples: uint64 = 0
    shaft_order: sequence[float64] = field(default_factory=list)
    mesh_order: sequence[float64] = field(default_factory=list)
    order_frequency: sequence[float64] = field(default_factory=list)
    order_rms: sequence[float64] = field(default_factory=list)
    order_phase: sequence[float64] = field(default_factory=list)


# --------------------------------------------------------------------------- rmw_dds_common
# Jazzy layout (Iron and later): Gid is 16 octets. ros2-client's `jazzy` feature
# publishes exactly this; Humble would be 24.


@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str = ""
    node_name: str = ""
    reader_gid_seq: sequence[Gid] = field(default_factory=list)
    writer_gid_seq: sequence[Gid] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: sequence[NodeEntitiesInfo] = field(default_factory=list)


# --------------------------------------------------------------------------- rcl_interfaces

# ParameterType constants (rcl_interfaces/msg/ParameterType.msg)
PARAMETER_NOT_SET = 0
PARAMETER_BOOL = 1
PARAMETER_INTEGER = 2
PARAMETER_DOUBLE = 3
PARAMETER_STRING = 4
PARAMETER_BYTE_ARRAY = 5
PARAMETER_BOOL_ARRAY = 6
PARAMETER_INTEGER_ARRAY = 7
PARAMETER_DOUBLE_ARRAY = 8
PARAMETER_STRING_ARRAY = 9


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8 = PARAMETER_NOT_SET
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[byte] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str] = field(default_factory=list)
    prefixes: sequence[str] = field(default_factory=list)


@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: sequence[str] = field(default_factory=list)


@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: sequence[ParameterValue] = field(default_factory=list)


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: sequence[SetParametersResult] = field(default_factory=list)


@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    prefixes: sequence[str] = field(default_factory=list)
    depth: uint64 = 0  # 0 = DEPTH_RECURSIVE


@dataclass
class ListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    result: ListParametersResult = field(default_factory=ListParametersResult)


def parameter_value_to_python(v: ParameterValue):
    """The JSON-friendly value of a ParameterValue (None when NOT_SET)."""
    return {
        PARAMETER_NOT_SET: lambda: None,
        PARAMETER_BOOL: lambda: bool(v.bool_value),
        PARAMETER_INTEGER: lambda: int(v.integer_value),
        PARAMETER_DOUBLE: lambda: float(v.double_value),
        PARAMETER_STRING: lambda: v.string_value,
        PARAMETER_BYTE_ARRAY: lambda: list(v.byte_array_value),
        PARAMETER_BOOL_ARRAY: lambda: [bool(b) for b in v.bool_array_value],
        PARAMETER_INTEGER_ARRAY: lambda: list(v.integer_array_value),
        PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
        PARAMETER_STRING_ARRAY: lambda: list(v.string_array_value),
    }.get(v.type, lambda: None)()


def parse_parameter_value(text: str) -> ParameterValue:
    """`--set-param` values: a plain number is a double (what the node's parameters
    are); `int:`, `bool:`, `str:` and `doubles:` (comma separated) prefixes select
    another type, so tests can also check that a wrongly typed set is refused."""
    kind, sep, rest = text.partition(":")
    if sep and kind == "int":
        return ParameterValue(type=PARAMETER_INTEGER, integer_value=int(rest))
    if sep and kind == "bool":
        return ParameterValue(type=PARAMETER_BOOL, bool_value=rest.strip().lower() in ("1", "true", "yes", "on"))
    if sep and kind == "str":
        return ParameterValue(type=PARAMETER_STRING, string_value=rest)
    if sep and kind == "doubles":
        vals = [float(x) for x in rest.split(",") if x.strip()]
        return ParameterValue(type=PARAMETER_DOUBLE_ARRAY, double_array_value=vals)
    return ParameterValue(type=PARAMETER_DOUBLE, double_value=float(text))


# ------------------------------------------- rmw_cyclonedds_cpp's service wire format
#
# rmw_cyclonedds_cpp puts `cdds_request_header_t { uint64_t guid; int64_t seq; }`
# (rmw_cyclonedds_cpp/src/serdata.hpp) at the start of the CDR body of every request
# and reply (Serialization.cpp, serialize_top_level for cdds_request_wrapper_t), then
# the Request/Response fields. The type names are the plain ROS ones: on the wire the
# header is just two leading fields. A client takes only replies whose guid is its
# own and matches seq (rmw_node.cpp, rmw_take_response_request). Used by
# param_services.py.


@dataclass
class CddsGetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = field(default_factory=list)


@dataclass
class CddsGetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    values: sequence[ParameterValue] = field(default_factory=list)


@dataclass
class CddsSetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
class CddsSetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    results: sequence[SetParametersResult] = field(default_factory=list)


@dataclass
class CddsListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    guid: uint64 = 0
    seq: int64 = 0
    prefixes: sequence[str] = field(default_factory=list)
    depth: uint64 = 0


@dataclass
class CddsListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    guid: uint64 = 0
    seq: int64 = 0
    result: ListParametersResult = field(default_factory=ListParametersResult)
