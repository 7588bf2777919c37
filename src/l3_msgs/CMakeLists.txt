cmake_minimum_required(VERSION 3.8)
project(l3_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Status.msg"
  "msg/BatchState.msg"
  "msg/BatchAction.msg"
  "msg/Case.msg"
  "msg/CaseBaseInfo.msg"
  "msg/ActionMapping.msg"
  "msg/EpisodeStats.msg"
  "msg/ExperimentStatus.msg"
  "msg/CaseUsage.msg"
  "msg/CurvePoint.msg"
  "srv/ResetDomain.srv"
  "srv/StepDomain.srv"
  "srv/BuildCaseBase.srv"
  "srv/InsertCases.srv"
  "srv/QueryCases.srv"
  "srv/ListCases.srv"
  "srv/DescribeCaseBase.srv"
  "srv/CaseBaseFile.srv"
  "srv/MapAction.srv"
  "srv/GetMappingTable.srv"
  "srv/ReleaseDomain.srv"
  "srv/RecordCaseUsage.srv"
  "srv/GetCaseUsage.srv"
  "action/RunJob.action"
  "action/LearnMapping.action"
  "action/LearnStateMapping.action"
  DEPENDENCIES std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
